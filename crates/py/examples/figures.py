"""Fig. 4 and Fig. 8 of the paper from Python (matplotlib): the tracking landing's position and
velocity, and the field-of-view domain of starts that keep the target in view and land.

    pip install ./crates/py matplotlib
    python crates/py/examples/figures.py [OUT_DIR]        # from the repository's root

Fig. 8's domain is flown start by start through ``ofuav.fly`` (a 21 x 21 grid of starts at
20 m here; ``ofsim sweep data/scenarios/fov_domain.toml`` flies the report's 41 x 41).
"""

import pathlib
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ofuav  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[3]


def fig4(out):
    f = ofuav.fly(ROOT / "data/scenarios/tracking.toml")
    log = f.log
    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    for k, c in zip("xyz", ("C0", "C1", "C2")):
        ax[0].plot(log["t_s"], log[f"{k}_ned_m"], c, label=f"{k} (NED)")
        ax[1].plot(log["t_s"], log[f"v{k}_ned_m_s"], c, label=f"v{k} (NED)")
    ax[0].set_ylabel("position, m")
    ax[1].set_ylabel("velocity, m/s")
    ax[1].set_xlabel("time, s")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right")
    s = f.summary
    fig.suptitle(
        f"Fig. 4: tracking, impact {s['impact_speed_m_s']:.2f} m/s, "
        f"{s['landing_error_m']:.2f} m from the target"
    )
    fig.savefig(out / "fig4_tracking.png", dpi=120)
    return s


def fig8(out, n=21):
    """Starts at 20 m over a grid of (x, y), as ``data/scenarios/fov_domain.toml``'s sweep."""
    xs = np.linspace(-40.0, 40.0, n)
    scenario = ROOT / "data/scenarios/fov_domain.toml"
    landed = np.zeros((n, n), bool)
    t0 = time.perf_counter()
    for i, y in enumerate(xs):
        for j, x in enumerate(xs):
            start = [float(x), float(y), -20.0]
            f = ofuav.fly(scenario, {"initial.position_ned_m": start}, log=False)
            landed[i, j] = f.landed_safely
    secs = time.perf_counter() - t0
    fig, ax = plt.subplots(figsize=(6, 5.5))
    ax.pcolormesh(xs, xs, landed, cmap="Greens", shading="nearest", vmin=0, vmax=1.3)
    ax.plot([0], [0], "k+", ms=12, label="target")
    ax.set_xlabel("x at the start (north), m")
    ax.set_ylabel("y at the start (east), m")
    ax.set_aspect("equal")
    ax.legend(loc="upper right")
    ax.set_title(f"Fig. 8: starts at 20 m that land (green), {n * n} flights in {secs:.1f} s")
    fig.savefig(out / "fig8_fov_domain.png", dpi=120)
    return landed.mean(), secs


def main():
    out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "report-python")
    out.mkdir(parents=True, exist_ok=True)
    s = fig4(out)
    share, secs = fig8(out)
    print(f"fig4: {s['exit_reason']}")
    print(f"fig8: {100 * share:.0f} % of the starts land ({secs:.1f} s); wrote {out}/")


if __name__ == "__main__":
    main()
