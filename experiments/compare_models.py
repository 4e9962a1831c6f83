"""BEMT and UVLM along one optimization history (the study's Figs. 5-8 in spirit).

For a committed run (experiments/results/<case>/history.jsonl), evaluates the design of every
k-th iteration up to the final design (result.json's when the run has finished, else the last
record) with both models at the case's settings (forward only, one compilation per model), and
draws:

* efficiency and thrust of both models vs iteration (the optimizer followed the case's model);
* for the initial and final designs: normal and circumferential loading along the blade
  (UVLM: last-revolution mean per blade) and the local lift coefficient; BEMT's local angle of
  attack and drag coefficient (the UVLM reports strip cl only).

    python experiments/compare_models.py case2 [--every 10]

Writes experiments/results/<case>/models_along_history.png and .json (the numbers plotted).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import time

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from proprotor_jax.optimizers.history import read_history  # noqa: E402
from proprotor_jax.problem import DesignProblem, analyze, design_from_scaled  # noqa: E402

EXPERIMENTS = pathlib.Path(__file__).resolve().parent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case")
    parser.add_argument("--every", type=int, default=10, help="evaluate every k-th iteration")
    args = parser.parse_args(argv)
    out_dir = EXPERIMENTS / "results" / args.case
    history = read_history(out_dir / "history.jsonl")
    if not history:
        raise SystemExit(f"no history in {out_dir}")
    prob = DesignProblem.from_case(args.case.removesuffix("_auglag"))
    x0 = prob.initial_point()
    # the final design is result.json's (a run may keep an earlier KKT point than its last
    # record, e.g. after a tie restart that did not improve), else the last record's
    result_path = out_dir / "result.json"
    final = json.loads(result_path.read_text()) if result_path.is_file() else None
    last = len(history)
    if final is not None:
        last = next((r["iteration"] for r in history if np.array_equal(r["x"], final["x"])), last)
    picks = [0] + [i for i in range(args.every - 1, last, args.every)]
    if picks[-1] != last:
        picks.append(last)
    xs = [x0 if i == 0 else np.asarray(history[i - 1]["x"]) for i in picks]
    if final is not None:
        xs[-1] = np.asarray(final["x"])
    settings = {"uvlm": dataclasses.replace(prob.settings, model="uvlm"),
                "bemt": dataclasses.replace(prob.settings, model="bemt")}
    values, finals = {}, {}
    for model, s in settings.items():
        t0 = time.perf_counter()
        fn = jax.jit(lambda x, s=s: analyze(design_from_scaled(x, s), s, with_oaspl=False, details=True))
        rows = [{k: np.asarray(v) for k, v in fn(jnp.asarray(x)).items()} for x in xs]
        values[model] = {"efficiency": [float(r["efficiency"]) for r in rows],
                         "thrust": [float(r["thrust"]) for r in rows]}
        finals[model] = (rows[0], rows[-1])
        print(f"{model}: {len(xs)} designs in {time.perf_counter() - t0:.1f} s (incl. compilation)")

    fig, ax = plt.subplots(2, 3, figsize=(15, 7.5), constrained_layout=True)
    for model, style in (("uvlm", "o-"), ("bemt", "s--")):
        ax[0, 0].plot(picks, values[model]["efficiency"], style, label=model.upper())
        ax[0, 1].plot(picks, values[model]["thrust"], style, label=model.upper())
    ax[0, 1].axhline(prob.thrust_target, color="k", lw=0.8, ls=":", label=f"target ({prob.settings.model.upper()})")
    ax[0, 0].set(xlabel="iteration", ylabel="efficiency", title=f"{args.case}: both models along the history")
    ax[0, 1].set(xlabel="iteration", ylabel="thrust [N]", title="thrust")
    for model, color in (("uvlm", "C0"), ("bemt", "C1")):
        for d, style, label in ((finals[model][0], ":", "initial"), (finals[model][1], "-", "final")):
            r = d["radii"] / prob.settings.rotor.tip_radius
            ax[1, 0].plot(r, d["Np"], style, color=color, label=f"{model.upper()} {label}")
            ax[1, 1].plot(r, d["Tp"], style, color=color, label=f"{model.upper()} {label}")
            ax[0, 2].plot(r, d["cl"], style, color=color, label=f"{model.upper()} {label}")
    for d, style, label in ((finals["bemt"][0], ":", "initial"), (finals["bemt"][1], "-", "final")):
        r = d["radii"] / prob.settings.rotor.tip_radius
        ax[1, 2].plot(r, np.rad2deg(d["alpha"]), style, color="C1", label=f"BEMT alpha {label}")
        ax[1, 2].plot(r, 100 * d["cd"], style, color="C2", label=f"BEMT 100 cd {label}")
    ax[1, 0].set(xlabel="r / R_tip", ylabel="Np [N/m]", title="normal loading (per blade)")
    ax[1, 1].set(xlabel="r / R_tip", ylabel="Tp [N/m]", title="circumferential loading (per blade)")
    ax[0, 2].set(xlabel="r / R_tip", ylabel="cl", title="local lift coefficient")
    ax[1, 2].set(xlabel="r / R_tip", ylabel="alpha [deg], 100 cd", title="BEMT angle of attack and drag")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.savefig(out_dir / "models_along_history.png", dpi=120)
    plt.close(fig)
    record = {"case": args.case, "iterations": picks, **{m: values[m] for m in values}}
    (out_dir / "models_along_history.json").write_text(json.dumps(record, indent=2))
    print(json.dumps(record))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
