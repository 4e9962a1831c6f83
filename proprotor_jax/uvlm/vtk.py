"""ParaView export of the lattice and the wake (legacy VTK polydata, ASCII). I/O only.

Usage::

    sim = pj.uvlm.simulate(rotor=rotor, ...,
                           numerics=pj.uvlm.LatticeNumerics(snapshot_steps=(0, 20, 40)))
    from proprotor_jax.uvlm import vtk
    paths = vtk.export_snapshots(sim, "out/uvlm")   # one .vtk file per snapshot

Each file holds the vortex-ring lattices of every stored surface and their wakes as quads;
cell data ``gamma`` is the ring circulation [m^2/s] (bound rings: 0 where not available) and
``kind`` is 0 for bound rings, 1 for wake rings. Only wake rows already shed (non-zero
circulation) are written. Symmetric rotor runs store blade 1 only; ``images`` (default on)
writes the other blades' lattices and wakes rotated into place.
"""

from __future__ import annotations

import os

import numpy as np

from .lattice import rotation_about_minus_x


def _quads(nodes):
    """(P, 3) points and (Q, 4) quads of a grid of nodes (R+1, n+1, 3)."""
    r1, n1 = nodes.shape[:2]
    idx = np.arange(r1 * n1).reshape(r1, n1)
    quads = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], -1).reshape(-1, 4)
    return nodes.reshape(-1, 3), quads


def write_polydata(path, grids):
    """Write ``grids`` = list of (nodes (R+1, n+1, 3), gamma (R, n), kind int) to ``path``."""
    points, polys, gam, kind, offset = [], [], [], [], 0
    for nodes, gamma, k in grids:
        p, q = _quads(np.asarray(nodes, dtype=np.float64))
        points.append(p)
        polys.append(q + offset)
        gam.append(np.asarray(gamma, dtype=np.float64).reshape(-1))
        kind.append(np.full(q.shape[0], k, dtype=int))
        offset += p.shape[0]
    points, polys = np.concatenate(points), np.concatenate(polys)
    gam, kind = np.concatenate(gam), np.concatenate(kind)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as fh:
        fh.write("# vtk DataFile Version 3.0\nproprotor_jax uvlm\nASCII\nDATASET POLYDATA\n")
        fh.write(f"POINTS {points.shape[0]} double\n")
        np.savetxt(fh, points, fmt="%.9g")
        fh.write(f"POLYGONS {polys.shape[0]} {5 * polys.shape[0]}\n")
        np.savetxt(fh, np.hstack([np.full((polys.shape[0], 1), 4), polys]), fmt="%d")
        fh.write(f"CELL_DATA {polys.shape[0]}\nSCALARS gamma double 1\nLOOKUP_TABLE default\n")
        np.savetxt(fh, gam, fmt="%.9g")
        fh.write("SCALARS kind int 1\nLOOKUP_TABLE default\n")
        np.savetxt(fh, kind, fmt="%d")
    return path


def export_snapshots(sim, prefix, images: bool = True):
    """Write one file ``{prefix}_{step:05d}.vtk`` per snapshot of ``sim``; returns the paths."""
    paths = []
    for step, wakes, rings in sim.snapshots:
        grids = []
        for wake, ring in zip(wakes, rings):
            wn, wg, rn = np.asarray(wake.nodes), np.asarray(wake.gamma), np.asarray(ring)
            rotations = [np.eye(3)]
            if images and sim.num_blades > 1 and wn.shape[0] == 1 and rn.shape[0] == 1 and sim.Np.shape[1] > 1:
                rotations = [np.asarray(rotation_about_minus_x(2 * np.pi * k / sim.num_blades))
                             for k in range(sim.num_blades)]
            for s in range(wn.shape[0]):
                shed = int(np.sum(np.any(wg[s] != 0.0, axis=1)))
                for rot in rotations:
                    grids.append((rn[s] @ rot.T, np.zeros((rn.shape[1] - 1, rn.shape[2] - 1)), 0))
                    if shed > 0:
                        grids.append((wn[s, : shed + 1] @ rot.T, wg[s, :shed], 1))
        paths.append(write_polydata(f"{prefix}_{step:05d}.vtk", grids))
    return paths


__all__ = ["export_snapshots", "write_polydata"]
