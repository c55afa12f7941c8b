"""What ``nxtsim calibrate`` writes: the robot file, the text report and ``calibration.png``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from nxtsim.analysis.calibration import Calibration, contact_rows
from nxtsim.analysis.contact_fit import CHI2_95, CONTACT_BOX
from nxtsim.robot.spec import RobotSpec

__all__ = ["robot_toml", "report_text", "plot_calibration"]

_MOTOR_SHOWN = (
    "motor_speed_per_volt_dps",
    "motor_gain_right",
    "motor_time_constant_ms",
    "brake_time_constant_ms",
    "motor_deadband_v",
    "command_latency_ms",
    "battery_v",
)


def robot_toml(cal: Calibration) -> str:
    """The robot file: every fitted or kept field, each with where it came from as a comment."""
    default = RobotSpec()
    lines = [
        "# nxtsim robot file: calibrated from " + ", ".join(log.name for log in cal.logs),
        f"# (task {cal.task}, contacts simulated in arena {cal.arena}); use it with",
        "# nxtsim run --robot FILE or nxtsim reproduce --robot FILE",
    ]
    shown = list(_MOTOR_SHOWN) + list(CONTACT_BOX)
    for name in shown:
        value = cal.fields.get(name, getattr(default, name))
        note = cal.notes.get(name, "fitted to the encoder counts")
        lines.append(f"{name} = {value!r}  # {note}")
    for name, value in cal.fields.items():
        if name not in shown:
            lines.append(f"{name} = {value!r}")
    return "\n".join(lines) + "\n"


def _row_text(r: dict | None) -> str:
    if not r or not r["n"]:
        return f"{'-':>5} {'-':>6} {'':<14}"
    return f"{r['n']:>5} {r['freed']:>6.2f} [{r['ci'][0]:.2f}, {r['ci'][1]:.2f}]  "


def report_text(cal: Calibration) -> str:
    """The report: the logs, the fitted figures, the contact tables side by side, what is open."""
    out = [f"calibration of {cal.task} log(s) in {cal.seconds:.0f} s"]
    for log in cal.logs:
        kind = "real brick" if log.real else "simulator"
        out.append(
            f"  {log.name}: {len(log.s)} steps ({kind}), a step every {log.period_ms:.0f} ms, "
            f"{int(log.fresh.sum())} with encoder counts, {log.battery_readings} battery readings"
        )
    m = cal.motors
    out += ["", f"motors (encoder replay, {m.rows} steps, rms {m.rms_deg:.1f} deg per step):"]
    for name in _MOTOR_SHOWN:
        value = cal.fields.get(name, getattr(RobotSpec(), name))
        se = m.stderr.get(name)
        err = f" +- {1.96 * se:.3g}" if se is not None and math.isfinite(se) else ""
        out.append(f"  {name:<26} {value!r:>9}{err:<12} {cal.notes.get(name, 'fitted')}")
    out += ["", "contacts:"]
    if cal.contacts is None:
        out.append("  " + cal.notes[next(iter(CONTACT_BOX))])
    else:
        c = cal.contacts
        out.append(f"  ({c.simulations} simulations of the design; deviance {c.deviance_min:.1f})")
        for name in CONTACT_BOX:
            out.append(f"  {name:<26} {c.values[name]:>9.3g}   {cal.notes[name]}")
        for d in c.flat_directions:
            out.append("  flat direction: " + ", ".join(f"{v:+.2f} {n}" for n, v in d.items()))
        out += ["", _table(cal)]
    out += ["", "not pinned down by the log(s): " + (", ".join(cal.not_pinned()) or "none")]
    out.append(
        "  (a motor figure: its 95 % interval from the fit's Jacobian reaches past 25 % of its "
        "value; a contact figure: its 95 % bootstrap interval, log and simulations resampled, "
        "covers more than half the search box)"
    )
    return "\n".join(out) + "\n"


def _table(cal: Calibration) -> str:
    log_rows, fit_rows = contact_rows(cal.log_counts), contact_rows(cal.fit_counts)
    lines = [
        "contact table: freed share (s' = s1) with Wilson 95 % intervals",
        f"{'s':<4}{'a':<4}{'log: n':>7} {'freed':>6} {'interval':<14}  "
        f"{'fitted: n':>9} {'freed':>6} {'interval':<14}",
    ]
    for cell in sorted(set(log_rows) | set(fit_rows)):
        s, a = cell
        lines.append(
            f"s{s:<3}a{a:<3} {_row_text(log_rows.get(cell))}   {_row_text(fit_rows.get(cell))}"
        )
    return "\n".join(lines)


def plot_calibration(cal: Calibration, out: str | Path) -> Path:
    """``calibration.png``: encoder fit (trace, scatter), contact table, contact profiles."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(15, 8.5))
    grid = fig.add_gridspec(2, 4)
    _plot_trace(cal, fig.add_subplot(grid[0, :2]))
    _plot_scatter(cal, fig.add_subplot(grid[0, 2]))
    _plot_table(cal, fig.add_subplot(grid[0, 3]))
    for j, name in enumerate(CONTACT_BOX):
        _plot_profile(cal, name, fig.add_subplot(grid[1, j]))
    fig.suptitle(f"nxtsim calibrate: {', '.join(log.name for log in cal.logs)} ({cal.task})")
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def _plot_trace(cal: Calibration, ax) -> None:
    obs, pred = cal.motors.observed[0], cal.motors.predicted[0]
    n = min(len(obs), 120)
    steps = np.arange(1, n + 1)
    ax.plot(steps, pred[:n, 0], color="tab:blue", lw=1.2, label="left, fitted replay")
    ax.plot(steps, obs[:n, 0], "o", color="tab:blue", ms=3, label="left, log")
    ax.plot(steps, pred[:n, 1], color="tab:orange", lw=1.2, label="right, fitted replay")
    ax.plot(steps, obs[:n, 1], "s", color="tab:orange", ms=3, label="right, log")
    ax.set_xlabel("step")
    ax.set_ylabel("encoder increase per step (deg)")
    ax.set_title(f"encoder trace, first {n} steps of {cal.logs[0].name} (gaps: bumper pressed)")
    ax.legend(fontsize=8, ncol=2, loc="lower right")


def _plot_scatter(cal: Calibration, ax) -> None:
    for obs, pred in zip(cal.motors.observed, cal.motors.predicted, strict=True):
        ok = np.isfinite(obs)
        ax.plot(pred[ok], obs[ok], ".", ms=2, alpha=0.4, color="tab:green")
    lim = [min(ax.get_xlim()[0], ax.get_ylim()[0]), max(ax.get_xlim()[1], ax.get_ylim()[1])]
    ax.plot(lim, lim, color="black", lw=0.8)
    ax.set_xlabel("replayed count (deg)")
    ax.set_ylabel("logged count (deg)")
    ax.set_title(f"all steps: rms {cal.motors.rms_deg:.1f} deg")


def _plot_table(cal: Calibration, ax) -> None:
    log_rows, fit_rows = contact_rows(cal.log_counts), contact_rows(cal.fit_counts)
    cells = [c for c in sorted(log_rows) if log_rows[c]["n"]]
    for offset, rows, colour, label in (
        (-0.15, log_rows, "black", "log"),
        (0.15, fit_rows, "tab:red", "fitted simulator"),
    ):
        xs, ys, lo, hi = [], [], [], []
        for i, cell in enumerate(cells):
            r = rows.get(cell)
            if r and r["n"]:
                xs.append(i + offset)
                ys.append(r["freed"])
                lo.append(max(0.0, r["freed"] - r["ci"][0]))  # rounding at 0 and 1
                hi.append(max(0.0, r["ci"][1] - r["freed"]))
        ax.errorbar(xs, ys, yerr=[lo, hi], fmt="o", color=colour, ms=4, capsize=2, label=label)
    ax.set_xticks(range(len(cells)))
    ax.set_xticklabels([f"s{s}a{a}" for s, a in cells], rotation=60, fontsize=8)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("freed share (95 % interval)")
    ax.set_title("contact transitions")
    ax.legend(fontsize=8)


def _plot_profile(cal: Calibration, name: str, ax) -> None:
    ax.set_title(name, fontsize=10)
    ax.set_xlabel(name)
    if cal.contacts is None:
        ax.text(0.5, 0.5, "not fitted", ha="center", va="center", transform=ax.transAxes)
        return
    values, dev = cal.contacts.profiles[name]
    ax.plot(values, dev, "o-", color="tab:purple", ms=3)
    ax.axhline(CHI2_95, color="grey", ls="--", lw=0.8, label="95 % (3.84)")
    ax.axvline(cal.contacts.values[name], color="tab:red", lw=1, label="written")
    ax.axvline(getattr(RobotSpec(), name), color="black", ls=":", lw=1, label="default")
    if CONTACT_BOX[name][2]:
        from matplotlib.ticker import FormatStrFormatter, NullFormatter

        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_ylim(0, max(10.0, min(max(dev), 60.0)))
    ax.set_ylabel("profile deviance (log noise only)")
    state = "pinned" if cal.contacts.pinned[name] else "NOT pinned down"
    ax.set_title(f"{name}: {state}", fontsize=10)
    ax.legend(fontsize=7)
