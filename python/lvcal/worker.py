"""``lvcal-worker``: the ``worker`` program (the same command line), for ``run(..., local=N)`` and
for serving simulations from a machine that has this package but not the binaries."""

import sys

from . import _native


def main() -> None:
    """Serves simulations over gRPC until stopped (``lvcal-worker --help``)."""
    try:
        _native.worker(["lvcal-worker", *sys.argv[1:]])
    except _native.RunError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
