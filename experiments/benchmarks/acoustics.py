"""Benchmark: compact-F1A OASPL and its gradient for the study's case, and the BPM broadband
noise (and tonal + broadband dBA) beside it.

Case: baseline propeller (3 blades x 20 stations, 7000 rpm, V = 37.432 m/s, ISA sea level),
loads from pj.bemt.solve (or smooth synthetic loads if the BEMT is unavailable), the study's
microphone (4.3456, 2.2735, 2.7095) m moving with the rotor; default discretization
(128 source times over 2 revolutions, 128 observer times over 1 revolution, Akima).
Also 100 observers at once (one vmapped call). Broadband: pj.acoustics.rotor_broadband_noise
on the same BEMT sections (W, alpha*, phi), 32 emission azimuths per revolution x 3 blades x 20
stations x 31 bands (19.7 Hz-20.2 kHz), tripped, rounded tip, its gradient w.r.t. (W, alpha*,
omega, v_inf, observer) beside the tonal one w.r.t. (Np, Tp, omega, v_inf, observer); the total
(tonal + broadband) dBA and its gradient. Times are after compilation (median of repeats);
compile times are reported separately.

Run: /tmp/venv/bin/python experiments/benchmarks/acoustics.py [--figures]
(--figures also writes the baseline's directivity, time history and spectrum to
experiments/figures/acoustics_*.png, and its tonal + broadband band levels at the microphone,
a hemisphere map and a ground map to experiments/figures/noise_*.png)
"""

from __future__ import annotations

import os
import pathlib
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import proprotor_jax as pj

MIC = jnp.array([4.3456, 2.2735, 2.7095])
V_INF = 37.432


def _timed(fn, *args, repeats=20):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    compile_s = time.perf_counter() - t0
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        samples.append(time.perf_counter() - t0)
    return compile_s, float(np.median(samples))


def main():
    air = pj.Atmosphere()
    design = pj.baseline_design()
    rotor = pj.rotor_from_design(design, num_stations=20)
    omega = design.omega
    try:
        sol = pj.bemt.solve(rotor, v_inf=V_INF, omega=omega, air=air)
        Np, Tp, source = sol.Np, sol.Tp, "pj.bemt.solve"
    except Exception as exc:  # pragma: no cover - BEMT missing
        s = (np.asarray(rotor.radii) - rotor.radii[0]) / (rotor.radii[-1] - rotor.radii[0])
        Np, Tp, source = jnp.asarray(600 * s + 40), jnp.asarray(90 * np.sqrt(s + 0.05)), f"synthetic ({exc})"

    def level(Np, Tp, omega, v_inf, observer):
        return pj.acoustics.rotor_oaspl(rotor, Np, Tp, omega, v_inf, observer, air)

    args = (Np, Tp, jnp.asarray(omega), jnp.asarray(V_INF), MIC)
    value = jax.jit(level)
    value_grad = jax.jit(jax.value_and_grad(level, argnums=(0, 1, 2, 3, 4)))
    angles = jnp.linspace(0.05, np.pi - 0.05, 100)
    obs100 = pj.acoustics.observer_arc(float(jnp.linalg.norm(MIC)), angles, plane="xy")
    value100 = jax.jit(level)
    grad100 = jax.jit(jax.value_and_grad(lambda *a: jnp.sum(level(*a)), argnums=(0, 1, 2, 3)))
    args100 = args[:4] + (obs100,)

    rows = []
    for label, fn, a in (("tonal, 1 observer: OASPL", value, args),
                         ("tonal, 1 observer: OASPL + gradient", value_grad, args),
                         ("tonal, 100 observers (vmap): OASPL", value100, args100),
                         ("tonal, 100 observers: sum OASPL + gradient", grad100, args100)):
        c, t = _timed(fn, *a, repeats=20 if "1 observer" in label else 5)
        rows.append((label, c, t))
    rows += _broadband_rows(rotor, sol, omega, air, obs100) if source == "pj.bemt.solve" else []

    print(f"compact F1A benchmark: {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPU cores, jax {jax.__version__}, {jax.devices()[0].platform}")
    print(f"loads: {source}; OASPL at the study microphone = {float(value(*args)):.6f} dB")
    print(f"{'case':<52} {'compile [s]':>12} {'run [ms]':>10}")
    for label, c, t in rows:
        print(f"{label:<52} {c:12.2f} {1e3 * t:10.2f}")

    if "--figures" in sys.argv:
        from proprotor_jax.plotting.acoustics import plot_directivity, plot_history, plot_spectrum

        out = pathlib.Path(__file__).resolve().parents[1] / "figures"
        out.mkdir(exist_ok=True)
        hist = pj.acoustics.steady_rotor_noise(rotor, Np, Tp, omega, V_INF, MIC, True, air)
        plot_history(hist, out / "acoustics_baseline_history.png", title="baseline, study microphone")
        plot_spectrum(hist, out / "acoustics_baseline_spectrum.png", num_blades=3)
        fixed = pj.acoustics.directivity(rotor, Np, Tp, omega, V_INF, obs100, air,
                                         observer_moves_with_rotor=False)
        plot_directivity(np.asarray(angles), np.stack([np.asarray(value100(*args100)), np.asarray(fixed)]),
                         out / "acoustics_baseline_directivity.png",
                         title=f"baseline OASPL [dB], r = {float(jnp.linalg.norm(MIC)):.2f} m, 0 deg = +x",
                         labels=["moving with the rotor", "fixed in the air"])
        _noise_figures(rotor, sol, omega, air, out)
        print(f"figures written to {out}")


def _noise_figures(rotor, sol, omega, air, out):
    from proprotor_jax.plotting.noise import plot_band_levels, plot_ground_map, plot_hemisphere_map

    ac = pj.acoustics
    tot = ac.bemt_total_noise(rotor, sol, omega, V_INF, MIC, air)
    plot_band_levels(tot, out / "noise_baseline_bands.png",
                     title="baseline, study microphone (moving with the rotor)")
    pts, polar, azimuth = ac.hemisphere_observers(3.0, num_polar=10, num_azimuthal=24)
    hemi = ac.noise_map(rotor, sol, omega, V_INF, pts, air)
    plot_hemisphere_map(hemi, polar, azimuth, out / "noise_baseline_hemisphere.png",
                        title="baseline total dBA, r = 3 m, downstream hemisphere")
    ground, x, lat = ac.ground_grid_observers(30.0, (-90.0, 90.0), (-60.0, 60.0), 25, 17)
    gmap = ac.noise_map(rotor, sol, omega, V_INF, ground, air, observer_moves_with_rotor=False)
    plot_ground_map(gmap, x, lat, out / "noise_baseline_ground.png",
                    title="baseline total dBA on a plane 30 m below the hub")


def _broadband_rows(rotor, sol, omega, air, obs100):
    """Timings of the broadband model and of the tonal + broadband dBA (BEMT sections)."""
    base = pj.acoustics.bemt_sections(rotor, sol)
    opts = pj.acoustics.RotorBroadbandOptions(num_azimuths=32)

    def broadband(w, alpha, omega, v_inf, observer):
        sections = pj.acoustics.BladeSections(base.radii, base.chord, base.span, w, alpha,
                                              base.inflow_angle)
        return pj.acoustics.rotor_broadband_noise(sections, omega, v_inf, rotor.num_blades,
                                                  observer, True, air, opts)

    def total_dba(w, alpha, Np, Tp, omega, v_inf, observer):
        hist = pj.acoustics.steady_rotor_noise(rotor, Np, Tp, omega, v_inf, observer, True, air)
        bb = broadband(w, alpha, omega, v_inf, observer)
        return pj.acoustics.combine_tonal_broadband(hist, bb).oaspl_a_weighted

    def oaspl(*a):
        return broadband(*a).oaspl
    args = (base.speed, base.alpha, jnp.asarray(omega), jnp.asarray(V_INF), MIC)
    targs = args[:2] + (sol.Np, sol.Tp) + args[2:]
    args100 = args[:4] + (obs100,)
    value = jax.jit(oaspl)
    value_grad = jax.jit(jax.value_and_grad(oaspl, argnums=(0, 1, 2, 3, 4)))
    value100 = jax.jit(oaspl)
    grad100 = jax.jit(jax.value_and_grad(lambda *a: jnp.sum(oaspl(*a)), argnums=(0, 1, 2, 3)))
    tot = jax.jit(total_dba)
    tot_grad = jax.jit(jax.value_and_grad(total_dba, argnums=(0, 1, 2, 3, 4, 5)))
    rows = []
    for label, fn, a in (("broadband, 1 observer: OASPL", value, args),
                         ("broadband, 1 observer: OASPL + gradient", value_grad, args),
                         ("broadband, 100 observers (lax.map): OASPL", value100, args100),
                         ("broadband, 100 observers: sum OASPL + gradient", grad100, args100),
                         ("total (tonal + broadband), 1 observer: dBA", tot, targs),
                         ("total, 1 observer: dBA + gradient", tot_grad, targs)):
        c, t = _timed(fn, *a, repeats=20 if "1 observer" in label else 5)
        rows.append((label, c, t))
    print(f"broadband at the study microphone: OASPL {float(value(*args)):.3f} dB; "
          f"total {float(tot(*targs)):.3f} dBA")
    return rows


if __name__ == "__main__":
    main()
