"""Read a rotor described by tables (FLOWUnsteady's rotor-database format) into a Rotor.

A rotor file is a CSV of ``property,file,description`` rows: ``Rtip`` [m], ``Rhub`` [m],
``B`` (blade count) and ``blade`` (a blade file in the same folder). The blade file names
``chorddist`` (r/R, c/R), ``pitchdist`` (r/R, twist [deg]) and ``airfoil_files`` (position,
contour file, polar file; both in an ``airfoils`` folder beside the tables). The airfoil
position is FLOWUnsteady's normalized span position (r - Rhub)/(Rtip - Rhub), root 0 and tip 1
(``generate_rotor``'s documentation; the files' header says r/R, but the Reynolds numbers in
the DJI 9443 polar names are the chord Reynolds numbers at 5400 rpm at these span positions, not
at these r/R): it is converted to r/R = Rhub/Rtip + position (1 - Rhub/Rtip) on reading. Contours are
x/c, y/c listed from the trailing edge over the upper surface to the leading edge and back
along the lower surface; polars are CSV with columns Alpha [deg], Cl, Cd (Cm ignored), one
Reynolds number each. Sweep and height tables are read by nobody here: the lattice puts the
quarter-chord line on the radial axis (stated where the validations use it).

Between the tabulated airfoil sections the section properties are blended linearly in r/R
(:mod:`proprotor_jax.sections`, the implementation a config's ``[[rotor.section]]`` shares):
each section's polar is tabulated on one angle grid (:data:`SECTION_ALPHA`,
:func:`section_polar`), the polar of a station is (1 - w) P_a + w P_b on it, its camber line
likewise. Each section polar is extended beyond its tabulated angles to +-180 deg with flat-plate
coefficients (cl = 2 sin a cos a, cd = cd_edge + 2 sin^2 a, blended over 10 deg), which the
BEMT's bracketing needs and which no design point here reaches.
"""

from __future__ import annotations

import csv
import functools
import pathlib
from dataclasses import dataclass

import numpy as np

from ..airfoil import CAMBER_POINTS, Polar
from ..geometry import Rotor
from ..sections import station_section


@dataclass(frozen=True)
class TabulatedRotor:
    """A rotor as read from its tables (SI units; radii as fractions of the tip radius)."""

    name: str
    tip_radius: float
    hub_radius: float
    num_blades: int
    chord: tuple  # (r/R, c/R) arrays
    twist_deg: tuple  # (r/R, deg) arrays
    sections: tuple  # ((r/R, contour path, polar path), ...); r/R from the file's span position

    def rotor(self, num_stations: int = 30, stations=None) -> tuple[Rotor, np.ndarray]:
        """(Rotor, camber (n, CAMBER_POINTS)) at ``num_stations`` uniform stations between the
        blade root (the first chord-table radius, or the hub if larger), which becomes the
        rotor's hub radius, and the tip (or at the radii ``stations`` [m]): chord and twist
        interpolated linearly in the tables, one blended polar per station."""
        lo = max(float(self.chord[0][0]), self.hub_radius / self.tip_radius)
        if stations is None:
            frac = lo + (np.arange(num_stations) + 0.5) / num_stations * (1.0 - lo)
            hub = lo * self.tip_radius
        else:
            frac = np.asarray(stations, dtype=np.float64) / self.tip_radius
            hub = min(self.hub_radius, 0.999 * float(frac[0]) * self.tip_radius)
        chord = np.interp(frac, *self.chord) * self.tip_radius
        twist = np.deg2rad(np.interp(frac, *self.twist_deg))
        polars, camber = zip(*(self.section_at(f) for f in frac))
        rotor = Rotor(frac * self.tip_radius, chord, twist, hub, self.tip_radius, self.num_blades,
                      polar=tuple(polars))
        return rotor, np.stack(camber)

    def section_at(self, fraction: float) -> tuple[Polar, np.ndarray]:
        """(polar, camber line at CAMBER_POINTS) blended at r/R = ``fraction``
        (:func:`proprotor_jax.sections.station_section`)."""
        fractions = [s[0] for s in self.sections]
        polars = [section_polar(s[2]) for s in self.sections]
        camber = np.stack([camber_line(s[1]) for s in self.sections])
        return station_section(fractions, polars, fraction, camber, name=f"{self.name} r/R={fraction:.3f}")


#: angles [rad] on which a section polar file is tabulated (:func:`section_polar`): 5 deg
#: steps beyond +-30 deg, 0.5 deg within
SECTION_ALPHA = np.deg2rad(np.concatenate([np.arange(-180.0, -30.0, 5.0), np.arange(-30.0, 30.0, 0.5),
                                           np.arange(30.0, 180.1, 5.0)]))


@functools.lru_cache(maxsize=64)
def _cached_section_polar(path: str, digest: str | None) -> Polar:
    cl, cd = extended_coefficients(read_polar_table(path), SECTION_ALPHA)
    return Polar(SECTION_ALPHA, cl, cd, name=pathlib.Path(path).name)


def section_polar(path, digest: str | None = None) -> Polar:
    """The :class:`~proprotor_jax.Polar` of one section's polar CSV (columns Alpha [deg], Cl,
    Cd): :func:`extended_coefficients` on :data:`SECTION_ALPHA`, one Reynolds number. Read
    once per (path, ``digest``): pass the file's SHA-256 as ``digest`` to read an edited file
    again. ValueError naming the file when it is missing or does not parse."""
    return _cached_section_polar(str(path), digest)


def is_section_polar_file(path) -> bool:
    """Whether ``path`` is a polar CSV of this format: its first row names the columns
    Alpha, Cl and Cd (case-insensitive)."""
    rows = _read_rows(pathlib.Path(path))
    head = {h.strip().lower() for h in rows[0]} if rows else set()
    return {"alpha", "cl", "cd"} <= head


def _read_rows(path: pathlib.Path):
    if not path.is_file():
        raise ValueError(f"rotor tables: no file at {str(path)!r}")
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    return rows


def _two_columns(path: pathlib.Path):
    rows = _read_rows(path)[1:]
    try:
        data = np.array([[float(r[0]), float(r[1])] for r in rows])
    except (ValueError, IndexError) as exc:
        raise ValueError(f"rotor tables: {str(path)!r} needs two numeric columns after its header") from exc
    return data[:, 0], data[:, 1]


def read_rotor_tables(path) -> TabulatedRotor:
    """Read a rotor file (see the module docstring). Raises ValueError naming the file and
    the missing key or unreadable table."""
    path = pathlib.Path(path)
    props = {r[0].strip(): r[1].strip() for r in _read_rows(path)[1:]}
    for key in ("Rtip", "Rhub", "B", "blade"):
        if key not in props:
            raise ValueError(f"rotor tables: {str(path)!r} has no {key!r} row")
    folder = path.parent
    blade = {r[0].strip(): r[1].strip() for r in _read_rows(folder / props["blade"])[1:]}
    for key in ("chorddist", "pitchdist", "airfoil_files"):
        if key not in blade:
            raise ValueError(f"rotor tables: {props['blade']!r} has no {key!r} row")
    tip, hub = float(props["Rtip"]), float(props["Rhub"])
    try:
        rows = [(float(r[0]), r[1].strip(), r[2].strip()) for r in _read_rows(folder / blade["airfoil_files"])[1:]]
    except (ValueError, IndexError) as exc:
        raise ValueError(f"rotor tables: {blade['airfoil_files']!r} needs rows of position, contour file, "
                         "polar file") from exc
    # span position (r - Rhub)/(Rtip - Rhub) -> r/R (see the module docstring)
    sections = tuple((hub / tip + pos * (1.0 - hub / tip), folder / "airfoils" / contour, folder / "airfoils" / polar)
                     for pos, contour, polar in rows)
    return TabulatedRotor(path.stem, tip, hub, int(props["B"]),
                          _two_columns(folder / blade["chorddist"]),
                          _two_columns(folder / blade["pitchdist"]), sections)


def read_polar_table(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(alpha [rad], cl, cd) of a polar CSV with columns Alpha [deg], Cl, Cd."""
    rows = _read_rows(pathlib.Path(path))
    head = [h.strip().lower() for h in rows[0]]
    try:
        ia, il, id_ = head.index("alpha"), head.index("cl"), head.index("cd")
        data = np.array([[float(r[ia]), float(r[il]), float(r[id_])] for r in rows[1:]])
    except (ValueError, IndexError) as exc:
        raise ValueError(f"rotor tables: {str(path)!r} needs numeric columns Alpha, Cl, Cd") from exc
    order = np.argsort(data[:, 0])
    data = data[order]
    keep = np.concatenate([[True], np.diff(data[:, 0]) > 0])
    return np.deg2rad(data[keep, 0]), data[keep, 1], data[keep, 2]


def extended_coefficients(table, alpha):
    """(cl, cd) of ``table`` = (alpha, cl, cd) at ``alpha`` [rad]: linear inside the table,
    flat-plate coefficients beyond it (blended in over 10 deg)."""
    a, cl, cd = table
    cl_in, cd_in = np.interp(alpha, a, cl), np.interp(alpha, a, cd)
    cd_edge = np.where(alpha > a[-1], cd[-1], cd[0])
    cl_fp = 2.0 * np.sin(alpha) * np.cos(alpha)
    cd_fp = cd_edge + 2.0 * np.sin(alpha) ** 2
    beyond = np.maximum(alpha - a[-1], a[0] - alpha)
    w = np.clip(beyond / np.deg2rad(10.0), 0.0, 1.0)
    return (1 - w) * cl_in + w * cl_fp, (1 - w) * cd_in + w * np.maximum(cd_fp, cd_in)


def camber_line(path) -> np.ndarray:
    """Mean camber height / chord at CAMBER_POINTS chord fractions of a contour file (x/c,
    y/c from the trailing edge over the upper surface to the leading edge and back)."""
    x, y = _two_columns(pathlib.Path(path))
    le = int(np.argmin(x))
    upper_x, upper_y = x[: le + 1][::-1], y[: le + 1][::-1]
    lower_x, lower_y = x[le:], y[le:]
    s = np.linspace(0.0, 1.0, CAMBER_POINTS)
    xs = float(x[le]) + s * (1.0 - float(x[le]))
    up = np.interp(xs, upper_x, upper_y)
    lo = np.interp(xs, lower_x, lower_y)
    camber = 0.5 * (up + lo)
    return camber - (camber[0] + s * (camber[-1] - camber[0]))  # heights above the chord line


__all__ = ["TabulatedRotor", "read_rotor_tables", "read_polar_table", "extended_coefficients",
           "camber_line", "section_polar", "is_section_polar_file", "SECTION_ALPHA", "CAMBER_POINTS"]
