"""Figures for the acoustics: time histories, spectra and directivity (matplotlib, Agg).

Kept out of the physics modules: these functions only read arrays and write image files.
"""

from __future__ import annotations

import pathlib

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_history(hist, path, title=None):
    """Thickness, loading and total acoustic pressure [Pa] vs observer time [ms]."""
    plt = _plt()
    t = (np.asarray(hist.t) - np.asarray(hist.t)[..., :1]) * 1e3
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, np.asarray(hist.p_thickness), label="thickness")
    ax.plot(t, np.asarray(hist.p_loading), label="loading")
    ax.plot(t, np.asarray(hist.p), "k", lw=1.5, label="total")
    ax.set_xlabel("observer time from window start [ms]")
    ax.set_ylabel("acoustic pressure [Pa]")
    ax.legend()
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path = pathlib.Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_spectrum(hist, path, num_blades=None, title=None):
    """Narrowband SPL [dB] per bin; blade-passing harmonics marked when ``num_blades`` is set."""
    from ..acoustics.metrics import spl_spectrum

    plt = _plt()
    freq, spl = (np.asarray(a) for a in spl_spectrum(hist))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.stem(freq[1:], spl[1:], basefmt=" ")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("SPL [dB re 20 uPa]")
    ax.set_ylim(max(np.nanmin(spl[1:][np.isfinite(spl[1:])]), np.nanmax(spl[1:]) - 80), np.nanmax(spl[1:]) + 5)
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path = pathlib.Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_directivity(angles, levels, path, title=None, labels=None):
    """Polar plot of OASPL [dB] vs observer angle [rad] (0 = +x, downstream on the axis).

    ``levels`` is (M,) or (k, M) for k curves (``labels`` names them).
    """
    plt = _plt()
    angles = np.asarray(angles)
    levels = np.atleast_2d(np.asarray(levels))
    fig = plt.figure(figsize=(5, 5))
    ax = fig.add_subplot(projection="polar")
    for i, lv in enumerate(levels):
        ax.plot(angles, lv, marker="o", ms=3, label=None if labels is None else labels[i])
    ax.set_thetamin(float(np.rad2deg(angles.min())))
    ax.set_thetamax(float(np.rad2deg(angles.max())))
    finite = levels[np.isfinite(levels)]
    top = 5.0 * np.ceil(finite.max() / 5.0)
    ax.set_rlim(max(5.0 * np.floor(finite.min() / 5.0), top - 40.0), top)  # a 40 dB range
    ax.set_xlabel("OASPL [dB]")
    if labels is not None:
        ax.legend(loc="lower left")
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path = pathlib.Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


__all__ = ["plot_history", "plot_spectrum", "plot_directivity"]
