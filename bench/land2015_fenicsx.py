"""Land et al. (2015) Problem 2 with fenicsx-pulse: the peer for `bench/land2015.sh`.

The ellipsoid of the benchmark (endocardial radii 7 and 17 mm, epicardial 10 and 20 mm, cut
at 5 mm above the equator), meshed by cardiac-geometriesx with the reference point size
`--psize` (mm), isotropic Guccione law C = 10 kPa, b_f = b_t = b_fs = 1, incompressible
(Taylor–Hood P2/P1), base fixed, endocardial pressure raised to 10 kPa in `--steps` equal
steps — the problem lvcal's `land2015::problem2` solves. Prints one JSON line: the mesh's
degrees of freedom, the seconds the load steps took (meshing and form compilation apart) and
the deformed apices' longitudinal coordinate (mm; the mesh's long axis is x, the base at +5).
"""

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import cardiac_geometries
import dolfinx
import numpy as np
import pulse
from mpi4py import MPI


def constant(mesh, value, unit):
    return pulse.Variable(dolfinx.fem.Constant(mesh, dolfinx.default_scalar_type(value)), unit)


def dofs(space):
    index_map = space.dofmap.index_map
    return index_map.size_global * space.dofmap.index_map_bs


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--psize", type=float, default=3.0, help="mesh reference point size (mm)")
    parser.add_argument("--steps", type=int, default=10, help="equal pressure steps to 10 kPa")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    folder = Path(tempfile.mkdtemp(prefix="land2015-p2-"))
    cardiac_geometries.mesh.lv_ellipsoid(
        outdir=folder,
        r_short_endo=7.0,
        r_short_epi=10.0,
        r_long_endo=17.0,
        r_long_epi=20.0,
        psize_ref=args.psize,
        mu_base_endo=-math.acos(5 / 17),
        mu_base_epi=-math.acos(5 / 20),
        comm=comm,
    )
    geo = cardiac_geometries.geometry.Geometry.from_folder(comm=comm, folder=folder)
    geometry = pulse.Geometry.from_cardiac_geometries(geo, metadata={"quadrature_degree": 4})
    mesh = geometry.mesh
    material = pulse.Guccione(
        C=constant(mesh, 10.0, "kPa"),
        bf=constant(mesh, 1.0, "dimensionless"),
        bt=constant(mesh, 1.0, "dimensionless"),
        bfs=constant(mesh, 1.0, "dimensionless"),
    )
    model = pulse.CardiacModel(
        material=material, active=pulse.active_model.Passive(), compressibility=pulse.Incompressible()
    )
    pressure = dolfinx.fem.Constant(mesh, dolfinx.default_scalar_type(0.0))
    endo = pulse.NeumannBC(traction=pulse.Variable(pressure, "kPa"), marker=geo.markers["ENDO"][0])
    problem = pulse.StaticProblem(
        model=model,
        geometry=geometry,
        bcs=pulse.BoundaryConditions(neumann=(endo,)),
        parameters={"base_bc": pulse.BaseBC.fixed},
    )
    problem.solve()  # the unloaded state: compiles the forms outside the timed loop
    start = time.perf_counter()
    converged = 0
    for k in range(1, args.steps + 1):
        pressure.value = 10.0 * k / args.steps
        converged += bool(problem.solve())  # pulse's solve says whether Newton converged
    seconds = time.perf_counter() - start

    def apex(x_mm):
        """The deformed longitudinal coordinate of the apex point (x_mm, 0, 0)."""
        point = np.array([[x_mm, 0.0, 0.0]])
        tree = dolfinx.geometry.bb_tree(mesh, mesh.topology.dim)
        candidates = dolfinx.geometry.compute_collisions_points(tree, point)
        cells = dolfinx.geometry.compute_colliding_cells(mesh, candidates, point)
        u = problem.u.eval(point, cells.links(0)[:1])
        return x_mm + float(u[0])

    print(
        json.dumps(
            {
                "psize_mm": args.psize,
                "cells": mesh.topology.index_map(3).size_global,
                "dofs": dofs(problem.u.function_space) + dofs(problem.p.function_space),
                "converged_steps": converged,
                "solve_s": round(seconds, 2),
                "endo_apex_mm": apex(-17.0),
                "epi_apex_mm": apex(-20.0),
            }
        )
    )


if __name__ == "__main__":
    main()
