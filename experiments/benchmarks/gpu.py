"""The lattice on one accelerator: paper-size rotor and rotor + wing, float64 and float32.

The pure-JAX code path (``backend="jax"`` Biot-Savart kernel) is what a GPU runs; this script
times it where it runs, beside the native CPU kernel when it runs on a CPU. It installs
nothing; on a GPU machine (CUDA 12 driver), from the repository root:

    python3 -m venv .venv && . .venv/bin/activate
    pip install -e .
    pip install "jax[cuda12]==$(python -c 'import jax; print(jax.__version__)')"
    python experiments/benchmarks/gpu.py            # paper size; under 5 min on one H100

    python experiments/benchmarks/gpu.py --small    # smaller sizes (the default on a CPU)
    python experiments/benchmarks/gpu.py --smoke    # the tiniest sizes, rotor + wing only: CI
                                                    # keeps the script alive with it
                                                    # (tests/test_benchmarks_smoke.py)

What it measures, once per precision, each in its own child process (float32 needs
``jax_enable_x64`` off from the start, and a child's device memory and caches are its own):

1. the isolated rotor, paper size: ``pj.rotor_from_design(pj.baseline_design(),
   num_stations=20)``, ``num_chord=8``, 3 revolutions x 20 steps, free wake, v_inf 37.43234 m/s,
   omega from the design; forward (mean last-revolution thrust) and value + gradient
   (``jax.grad`` of that thrust w.r.t. the rotor's chord array);
2. the same with the study's wing (the case-6 wing of ``proprotor_jax/problem.py``: span 2 R,
   chord 0.919 R, 5 deg, tip leading edge at (R/4, 0, 0), on the -y side, 16 x 4 panels);
3. the Biot-Savart pair rate: (targets x segments) / time of ``kernel.induced_velocity``,
   forward and forward + reverse (one cotangent), for ``backend="jax"`` (block sizes 64, the
   library default, and 512) and, on a CPU in float64, ``"native"``.

Per row: the first call (compilation + one run; JAX's persistent compilation cache, on by
default in proprotor_jax, makes it shorter on a second run of the script) and the best of
``--repeats`` runs after it. float32 runs the pure-JAX kernel everywhere
(``PROPROTOR_JAX_NATIVE=0``: the native kernel is float64 only); its thrust is printed beside
float64's, the model being written and verified in float64 only (importing proprotor_jax
turns float64 on; the child turns it off again and silences JAX's float64-to-float32
truncation warnings).

Goal on one H100-class GPU (issue 24, item 5): paper-size value + gradient under 1 s.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

V_INF = 37.43234  # m/s, Mach 0.11 at sea level (the study's operating point)

# Per size: rotor stations, chordwise panels, revolutions, steps per revolution, the wake's
# static capacities (None: simulate's default, 1 with the native kernel and 3 with the JAX
# one), wing span x chord panels, kernel targets x segments, and the lattice runs. The smoke
# run exists to keep the script working, not for its numbers: compilation is nearly all of
# its time, so it compiles the fewest programs that still pass through every part of the
# script and of the model it times (rotor + wing: the blades and the wing; one wake capacity).
SIZES = {
    "paper": {"stations": 20, "num_chord": 8, "revolutions": 3, "steps": 20, "wake_chunks": None,
              "wing_panels": (16, 4), "kernel": (16384, 65536), "runs": ("rotor", "rotor + wing")},
    "small": {"stations": 8, "num_chord": 4, "revolutions": 2, "steps": 10, "wake_chunks": None,
              "wing_panels": (8, 2), "kernel": (2000, 8000), "runs": ("rotor", "rotor + wing")},
    "smoke": {"stations": 4, "num_chord": 2, "revolutions": 1, "steps": 4, "wake_chunks": 1,
              "wing_panels": (4, 2), "kernel": (64, 256), "runs": ("rotor + wing",)},
}
KERNEL_BLOCKS = (64, 512)


# ---- child: one precision -----------------------------------------------------------------
def best_time(fn, *args, repeats):
    """(first call [s], best of ``repeats`` later calls [s], last output)."""
    import jax

    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return first, min(times), out


def lattice_rows(size, repeats):
    """Forward and value + gradient of the isolated rotor and of rotor + wing."""
    import equinox as eqx
    import jax
    import numpy as np

    import proprotor_jax as pj
    from proprotor_jax.geometry import TIP_RADIUS

    design = pj.baseline_design()
    rotor = pj.rotor_from_design(design, num_stations=size["stations"])
    span_panels, chord_panels = size["wing_panels"]
    wing = pj.uvlm.Wing.rectangle(span=2 * TIP_RADIUS, chord=0.919 * TIP_RADIUS,
                                  incidence=np.deg2rad(5.0), tip_leading_edge=(TIP_RADIUS / 4, 0.0, 0.0),
                                  side=-1, num_span=span_panels, num_chord=chord_panels)
    rows = []
    for label in size["runs"]:
        w = wing if label == "rotor + wing" else None

        def thrust(chord, w=w):
            numerics = pj.uvlm.LatticeNumerics(num_revolutions=size["revolutions"],
                                               steps_per_revolution=size["steps"], num_chord=size["num_chord"],
                                               wake_chunks=size["wake_chunks"])
            sim = pj.uvlm.simulate(rotor=eqx.tree_at(lambda r: r.chord, rotor, chord), wing=w,
                                   v_inf=V_INF, omega=float(design.omega), numerics=numerics)
            return sim.mean_thrust_last_revolution

        first_f, run_f, value = best_time(jax.jit(thrust), rotor.chord, repeats=repeats)
        first_g, run_g, (value_g, grad) = best_time(jax.jit(jax.value_and_grad(thrust)), rotor.chord,
                                                     repeats=repeats)
        # a non-finite result is reported (as nan in the table), not raised: the timing of the
        # other rows is still worth having; the smoke test fails on it
        finite_grad = bool(np.all(np.isfinite(np.asarray(grad))))
        rows.append({"what": f"{label}, forward", "first": first_f, "run": run_f, "thrust": float(value)})
        rows.append({"what": f"{label}, value + grad", "first": first_g, "run": run_g,
                     "thrust": float(value_g) if finite_grad else float("nan"), "ratio": run_g / run_f})
    return rows


def kernel_rows(size, repeats, backends):
    """Pair rates of the Biot-Savart kernel on random segments in a rotor-wake-sized box."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from proprotor_jax.uvlm.kernel import DEFAULT_BLOCK, Segments, induced_velocity

    n, m = size["kernel"]
    rng = np.random.default_rng(0)
    points = jnp.asarray(rng.uniform(-0.3, 0.3, (n, 3)))
    a = rng.uniform(-0.3, 0.3, (m, 3))
    segs = Segments(jnp.asarray(a), jnp.asarray(a + rng.normal(0.0, 0.01, (m, 3))),
                    jnp.asarray(rng.normal(0.0, 0.1, m)), jnp.full(m, 1e-6))
    cotangent = jnp.asarray(rng.normal(size=(n, 3)))
    rows = []
    for backend, block in backends:
        def forward(p, s, backend=backend, block=block or DEFAULT_BLOCK):
            return induced_velocity(p, s, block=block, backend=backend)

        def reverse(p, s, w, forward=forward):
            return jax.vjp(forward, p, s)[1](w)

        _, t_f, v = best_time(jax.jit(forward), points, segs, repeats=repeats)
        _, t_r, _ = best_time(jax.jit(reverse), points, segs, cotangent, repeats=repeats)
        if not np.all(np.isfinite(np.asarray(v))):
            raise FloatingPointError(f"kernel {backend}: non-finite velocities")  # a kernel bug
        rows.append({"backend": backend, "block": block, "forward": t_f, "reverse": t_r,
                     "forward_rate": n * m / t_f, "reverse_rate": n * m / t_r})
    return rows


def child(precision, size_name, repeats):
    import warnings

    import jax

    import proprotor_jax as pj

    if precision == "float32":
        jax.config.update("jax_enable_x64", False)
        warnings.filterwarnings("ignore", message="Explicitly requested dtype")
    device = jax.devices()[0]
    if size_name == "auto":
        size_name = "paper" if device.platform != "cpu" else "small"
    size = SIZES[size_name]
    kernel_backend = pj.uvlm.kernel.resolve_backend(None)
    backends = [("jax", b) for b in KERNEL_BLOCKS]
    if kernel_backend == "native":
        backends.insert(0, ("native", None))
    out = {"precision": precision, "size": size_name, "platform": device.platform,
           "device": getattr(device, "device_kind", str(device)), "jax": jax.__version__,
           "lattice_kernel": kernel_backend,
           "threads": pj.uvlm.native.num_threads() if kernel_backend == "native" else None}
    out["lattice"] = lattice_rows(size, repeats)
    out["kernel"] = kernel_rows(size, repeats, backends)
    stats = device.memory_stats() if hasattr(device, "memory_stats") else None
    out["peak_memory_gb"] = (stats or {}).get("peak_bytes_in_use", 0) / 1e9 or None
    print("RESULT " + json.dumps(out), flush=True)


# ---- parent: run the children, print the table ---------------------------------------------
def run_child(precision, size_name, repeats, timeout):
    env = dict(os.environ)
    if precision == "float32":
        env["PROPROTOR_JAX_NATIVE"] = "0"
    cmd = [sys.executable, os.path.abspath(__file__), "--child", precision, "--size", size_name,
           "--repeats", str(repeats)]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout, check=False)
    for line in res.stdout.splitlines():
        if line.startswith("RESULT "):
            out = json.loads(line[len("RESULT "):])
            out["wall"] = time.perf_counter() - t0
            return out
    raise RuntimeError(f"{precision} child failed (exit {res.returncode}):\n{res.stdout[-2000:]}\n"
                       f"{res.stderr[-4000:]}")


def describe(size):
    span_panels, chord_panels = size["wing_panels"]
    return (f"3 blades x {size['stations']} stations x {size['num_chord']} chordwise, "
            f"{size['revolutions']} rev x {size['steps']} steps; wing {span_panels} x {chord_panels} panels; "
            f"kernel {size['kernel'][0]} targets x {size['kernel'][1]} segments")


def print_tables(results):
    r0 = results[0]
    print(f"device: {r0['device']} ({r0['platform']}), JAX {r0['jax']}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"sizes ({r0['size']}): {describe(SIZES[r0['size']])}")
    for r in results:
        kern = r["lattice_kernel"] + (f", {r['threads']} threads" if r["threads"] else "")
        peak = f", peak device memory {r['peak_memory_gb']:.2f} GB" if r["peak_memory_gb"] else ""
        print(f"{r['precision']}: lattice kernel {kern}{peak}, child wall time {r['wall']:.0f} s")
    print("\n| precision | lattice | first call [s] | best run [s] | value+grad / forward | thrust [N] |")
    print("|---|---|---|---|---|---|")
    for r in results:
        for row in r["lattice"]:
            ratio = f"{row['ratio']:.2f}" if "ratio" in row else ""
            print(f"| {r['precision']} | {row['what']} | {row['first']:.1f} | {row['run']:.3f} | {ratio} "
                  f"| {row['thrust']:.5f} |")
    print("(thrust: the mean last-revolution thrust; after value + grad, nan where the value or the"
          " gradient is not finite)")
    if len(results) == 2:
        for what in (row["what"] for row in results[0]["lattice"]):
            t64, t32 = (next(x["thrust"] for x in r["lattice"] if x["what"] == what) for r in results)
            print(f"{what}: thrust float32 vs float64, relative difference {abs(t32 / t64 - 1):.1e}")
    print("\n| precision | Biot-Savart kernel | block | forward [ms] | fwd+rev [ms] "
          "| forward [G pairs/s] | fwd+rev [G pairs/s] |")
    print("|---|---|---|---|---|---|---|")
    for r in results:
        for row in r["kernel"]:
            block = row["block"] if row["block"] is not None else "-"
            print(f"| {r['precision']} | {row['backend']} | {block} | {1e3 * row['forward']:.2f} "
                  f"| {1e3 * row['reverse']:.2f} | {row['forward_rate'] / 1e9:.3f} "
                  f"| {row['reverse_rate'] / 1e9:.3f} |")
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", help="smaller sizes (default on a CPU)")
    parser.add_argument("--smoke", action="store_true", help="the tiniest sizes (a CI check)")
    parser.add_argument("--precision", choices=("both", "float64", "float32"), default="both")
    parser.add_argument("--repeats", type=int, default=None,
                        help="timed runs after the first call (default 3; 1 with --smoke)")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per child process")
    parser.add_argument("--child", choices=("float64", "float32"), help=argparse.SUPPRESS)
    parser.add_argument("--size", default="auto", choices=("auto", *SIZES), help=argparse.SUPPRESS)
    args = parser.parse_args()
    repeats = args.repeats if args.repeats is not None else (1 if args.smoke else 3)
    if repeats < 1:
        raise ValueError(f"--repeats must be >= 1, got {repeats}")
    if args.child:
        child(args.child, args.size, repeats)
        return
    # the parent never starts a JAX backend: on a GPU it would take the memory the children need
    size_name = "smoke" if args.smoke else ("small" if args.small else "auto")
    precisions = ("float64", "float32") if args.precision == "both" else (args.precision,)
    results = []
    for precision in precisions:
        results.append(run_child(precision, size_name, repeats, args.timeout))
        size_name = results[0]["size"]  # "auto" resolved by the first child: the same sizes for all
    print_tables(results)


if __name__ == "__main__":
    main()
