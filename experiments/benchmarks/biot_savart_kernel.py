"""Biot-Savart kernel alone: reverse sweep against forward sweep, 1 and 3 stacked cotangents.

    python experiments/benchmarks/biot_savart_kernel.py [--repeats 7]

The problem's Jacobian runs the UVLM's reverse pass with 2 or 3 cotangents at once (thrust,
torque and, when constrained, OASPL), and the native kernel's reverse sweep is most of that
pass (in a JAX profile of the case-5 rotor's value and Jacobian, about two thirds of its
time). Per size (targets x segments, random segments in a 0.6 m box, as in a rotor wake) this
prints the best-of-N times of the forward call and of forward + reverse with one cotangent
and with three stacked ones, and the reverse sweep's cost in forward sweeps,
((fwd+rev) - fwd) / fwd: the ratios, measured in the same run, are what to compare across
machines and code versions. Run the code versions to compare one after the other in the same
session (the shared machine's load moves absolute times by 2-3 x), e.g. the older package
from a copy: ``PYTHONPATH=/tmp/old python experiments/benchmarks/biot_savart_kernel.py``.
"""

from __future__ import annotations

import argparse
import os
import time

import jax
import jax.numpy as jnp
import numpy as np

from proprotor_jax.uvlm import native  # importing proprotor_jax enables float64
from proprotor_jax.uvlm.kernel import Segments, induced_velocity, resolve_backend

jax.config.update("jax_enable_x64", True)  # explicit: the timings are float64


def best_time(fn, *args, repeats):
    jax.block_until_ready(fn(*args))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return min(times)


def case(num_targets, num_segments, repeats, seed=0):
    rng = np.random.default_rng(seed)
    points = jnp.asarray(rng.uniform(-0.3, 0.3, (num_targets, 3)))
    a = rng.uniform(-0.3, 0.3, (num_segments, 3))
    b = a + rng.normal(0.0, 0.01, (num_segments, 3))  # segments about 1.7 cm long
    segs = Segments(jnp.asarray(a), jnp.asarray(b), jnp.asarray(rng.normal(0.0, 0.1, num_segments)),
                    jnp.full(num_segments, 1e-6))
    cotangents = jnp.asarray(rng.normal(size=(3, num_targets, 3)))

    forward = jax.jit(induced_velocity)

    def with_reverse(k):
        def run(p, s, w):
            _, vjp = jax.vjp(induced_velocity, p, s)
            return jax.vmap(vjp)(w) if k > 1 else vjp(w[0])
        return jax.jit(run)

    t_f = best_time(forward, points, segs, repeats=repeats)
    t_1 = best_time(with_reverse(1), points, segs, cotangents[:1], repeats=repeats)
    t_3 = best_time(with_reverse(3), points, segs, cotangents, repeats=repeats)
    return t_f, t_1, t_3


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    if args.repeats < 1:
        raise ValueError(f"--repeats must be >= 1, got {args.repeats}")
    threads = f", {native.num_threads()} threads" if resolve_backend() == "native" else ""
    print(f"backend {resolve_backend()}{threads}, load average {os.getloadavg()[0]:.2f}, "
          f"best of {args.repeats}")
    print("| targets x segments | forward [ms] | fwd+rev, 1 cotangent [ms] | fwd+rev, 3 cotangents [ms] "
          "| reverse sweep, 1 / 3 cotangents [forward sweeps] |")
    print("|---|---|---|---|---|")
    for n, m in ((500, 2000), (1500, 8000), (4000, 10000)):
        t_f, t_1, t_3 = case(n, m, args.repeats)
        print(f"| {n} x {m} | {1e3 * t_f:.1f} | {1e3 * t_1:.1f} | {1e3 * t_3:.1f} "
              f"| {(t_1 - t_f) / t_f:.2f} / {(t_3 - t_f) / t_f:.2f} |")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
