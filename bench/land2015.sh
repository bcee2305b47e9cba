#!/usr/bin/env bash
# Land et al. (2015) Problem 2 side by side, one core each: lvcal's EFG at its lattices
# (`cargo bench -p lvcal-core --bench land2015 -- 2`) and fenicsx-pulse 0.12 (Taylor–Hood P2/P1
# tetrahedra on dolfinx 0.9) at its mesh sizes, so that cost is compared at matched accuracy
# (`docs/performance.md`, "Land et al. 2015 at converged resolution").
#
# dolfinx has no wheel on PyPI: on first use this builds a Debian trixie root under
# target/bench-fenicsx (debootstrap from the machine's configured Debian source, about 2 GB; needs root for
# debootstrap, mount and chroot) with Debian's python3-dolfinx, and pip-installs fenicsx-pulse
# and cardiac-geometriesx (the mesh) there.
# Usage: bench/land2015.sh [PSIZE ...]   the peer's reference point sizes in mm (default: 3 2)
set -euo pipefail
cd "$(dirname "$0")/.."
root=${BENCH_FENICSX_ROOT:-target/bench-fenicsx}
peer() { # runs a command in the trixie root, on the first core
  taskset -c 0 chroot "$root" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root \
    ADIOS2_ALWAYS_USE_MPI=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 "$@"
}
mounted=()
cleanup() { for m in "${mounted[@]}"; do umount "$m" || true; done; }
trap cleanup EXIT
mount_in() { # mount_in TYPE-OR-BIND SOURCE TARGET
  mkdir -p "$3"
  mountpoint -q "$3" && return
  if [ "$1" = bind ]; then mount --bind "$2" "$3"; else mount -t "$1" "$2" "$3"; fi
  mounted+=("$3")
}
if [ ! -e "$root/.ready" ]; then
  command -v debootstrap >/dev/null || apt-get install -y debootstrap
  # debootstrap's resolver leaves packages that need a virtual package unconfigured; apt in
  # the new root finishes them.
  # The machine's own configured Debian source (none named: debootstrap's default).
  mirror=$(grep -rhE '^(deb|URIs:)' /etc/apt/sources.list /etc/apt/sources.list.d/ 2>/dev/null \
    | grep -oE 'https?://[^ ]*/debian/?( |$)' | head -n 1 | tr -d ' ')
  debootstrap --variant=minbase --include=python3,python3-dolfinx,python3-pip trixie "$root" \
    ${mirror:+"$mirror"} || true
fi
mount_in proc proc "$root/proc"
mount_in bind /sys "$root/sys"
if [ ! -e "$root/.ready" ]; then
  cp /etc/resolv.conf "$root/etc/resolv.conf"
  cp /etc/ssl/certs/ca-certificates.crt "$root/root/host-ca.crt"
  peer env DEBIAN_FRONTEND=noninteractive apt-get -f install -y
  # gmsh's wheel links OpenGL and X libraries; adios4dolfinx needs ADIOS2's MPI bindings.
  peer env DEBIAN_FRONTEND=noninteractive apt-get install -y python3-adios2-mpi libglu1-mesa libgl1 \
    libxcursor1 libxft2 libxinerama1 libxrender1 libxext6 libxfixes3 libxi6 libxmu6
  peer env PIP_CERT=/root/host-ca.crt pip install --break-system-packages \
    fenicsx-pulse==0.12.0 cardiac-geometriesx==0.12.0 'adios4dolfinx<0.10'
  touch "$root/.ready"
fi
cp bench/land2015_fenicsx.py "$root/root/"
echo "lvcal (EFG, A_comp = 5000 kPa, one thread):"
taskset -c 0 cargo bench --quiet -p lvcal-core --bench land2015 -- 2
echo
echo "fenicsx-pulse 0.12 (P2/P1, incompressible, one process):"
for psize in ${*:-3 2}; do
  peer python3 /root/land2015_fenicsx.py --psize "$psize" 2>/dev/null | grep '^{'
done
