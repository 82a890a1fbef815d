"""The report's figures (matplotlib, Agg). Each function takes data and a path and writes one PNG."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from verification.analysis.christoffel import Material, wave_surface  # noqa: E402
from verification.analysis.results import RunResults  # noqa: E402

COLOURS = {"mps": "tab:red", "efit": "tab:blue", "fem": "tab:green", "reference": "black",
           "crosscheck": "tab:purple"}


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    except OSError as e:
        # matplotlib's own error names no file (a full disk: "No space left on device"); a half
        # written figure is not left behind
        Path(path).unlink(missing_ok=True)
        raise OSError(e.errno, e.strerror or str(e), str(path)) from None
    finally:
        plt.close(fig)
    return path


def _zero_panel(ax, title: str, text: str) -> None:
    """A panel that draws no curve, only says why (a component zero in the truth, e.g. by symmetry)."""
    ax.set_title(title)
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=10)
    ax.set_xticks([]), ax.set_yticks([])


# The three panels of a receiver's row: the seed's |u| (Fig. 2), then u1 and u3.
COMPONENTS = (("|u|", lambda tr: tr.magnitude), ("u1", lambda tr: tr.u1), ("u3", lambda tr: tr.u3))


def _history_axis(ax, label: str) -> None:
    """The axes of a displacement history panel (µs, µm)."""
    ax.set_xlabel("t (µs)")
    ax.set_ylabel(f"{label} (µm)")
    ax.grid(alpha=0.3)


def traces_figure(runs: dict[str, RunResults], receivers: list[str], path: Path, title: str,
                  zero_by_symmetry: dict[str, set[str]] | None = None) -> Path:
    """|u|(t), u1(t), u3(t) at each receiver for every run (the seed's Fig. 2 in the first panel).
    A component zero by symmetry at a receiver (zero_by_symmetry[receiver] holds "u1" for a
    receiver on the symmetry axis of a symmetric scene) is not plotted: its panel says so and
    gives the largest |value| among the runs (round-off), instead of drawing that noise."""
    zero = zero_by_symmetry or {}
    fig, axes = plt.subplots(len(receivers), 3, figsize=(13, 3.0 * len(receivers)), squeeze=False)
    for row, name in enumerate(receivers):
        for col, (label, fn) in enumerate(COMPONENTS):
            ax = axes[row][col]
            ax.set_title(f"{label} at {name}")
            if label in zero.get(name, set()):
                peak = max((float(np.max(np.abs(fn(r.receivers[name])))) for r in runs.values()
                            if name in r.receivers), default=0.0)
                _zero_panel(ax, f"{label} at {name}", f"{label} = 0 by symmetry\n(receiver on the symmetry axis)\n"
                            f"largest |{label}| of the runs: {peak:.1e} m")
                continue
            for key, r in runs.items():
                if name not in r.receivers:
                    continue
                tr = r.receivers[name]
                style = dict(color=COLOURS.get(key.split(":")[0], None), lw=1.0)
                if key == "reference":
                    style.update(lw=1.8, alpha=0.5)
                ax.plot(tr.t * 1e6, fn(tr) * 1e6, label=key, **style)
            _history_axis(ax, label)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def fig2_figure(runs: dict[str, RunResults], receiver: str, path: Path, title: str) -> Path:
    """The seed's Fig. 2 at one receiver: |u|(t) of every run over the reference, for the first screen."""
    fig, ax = plt.subplots(figsize=(6.2, 3.6))
    for key, r in runs.items():
        if receiver not in r.receivers:
            continue
        tr = r.receivers[receiver]
        style = dict(color=COLOURS.get(key.split(":")[0].split("_")[0], None), lw=1.0)
        if key == "reference":
            style.update(lw=2.2, alpha=0.45)
        elif "_" in key:
            style.update(ls="--")
        ax.plot(tr.t * 1e6, tr.magnitude * 1e6, label=key, **style)
    _history_axis(ax, f"|u| at {receiver}")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def group_velocity_figure(material: Material, path: Path, title: str) -> Path:
    """The seed's Fig. 1(b): qP and qS group-velocity curves."""
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    for mode, colour in (("qP", "tab:blue"), ("qS", "tab:orange")):
        v1, v3 = wave_surface(material, mode)
        ax.plot(v1 / 1e3, v3 / 1e3, color=colour, label=mode)
    ax.set_aspect("equal")
    ax.set_xlabel("V1 (km/s)")
    ax.set_ylabel("V3 (km/s)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)
    return _save(fig, path)


def snapshots_figure(runs: dict[str, RunResults], material: Material, source_x1: float,
                     path: Path, title: str, fronts: dict | None = None) -> Path:
    """|u| snapshots (rows: methods, columns: times) with the Christoffel fronts t V(phi) from the patch
    centre (qS, dashed orange) and, with `fronts` (report.front_overlay), the front check's own: the
    predicted qP front from the patch at each time (dashed white), its rays (dotted grey), the predicted
    front on each ray used (white circle) and the run's measured front there (red cross)."""
    keys = [k for k, r in runs.items() if r.snapshots]
    if not keys:
        raise ValueError("no run has snapshots")
    ncol = max(len(runs[k].snapshots) for k in keys)
    fig, axes = plt.subplots(len(keys), ncol, figsize=(3.6 * ncol, 2.2 * len(keys) + 0.6), squeeze=False)
    for row, key in enumerate(keys):
        r = runs[key]
        x1, x3 = r.snapshot_x1 * 1e3, r.snapshot_x3 * 1e3
        for col, s in enumerate(r.snapshots):
            ax = axes[row][col]
            mag = s.magnitude
            vmax = np.percentile(mag, 99.5) or 1.0
            ax.imshow(mag, extent=(x1[0], x1[-1], x3[-1], x3[0]), cmap="viridis", vmin=0, vmax=vmax,
                      aspect="equal", interpolation="nearest")
            modes = (("qS", "orange"),) if fronts else (("qP", "white"), ("qS", "orange"))
            for mode, colour in modes:
                v1, v3 = wave_surface(material, mode)
                fx, fz = source_x1 * 1e3 + s.t * v1 * 1e3, s.t * v3 * 1e3
                keep = fz >= 0
                ax.plot(np.where(keep, fx, np.nan), np.where(keep, fz, np.nan), color=colour,
                        lw=0.7, ls="--")
            if fronts:
                t_key = min(fronts["curves"], key=lambda t: abs(t - s.t))
                cx, cz = fronts["curves"][t_key]
                ax.plot(cx * 1e3, cz * 1e3, color="white", lw=0.7, ls="--")
                for (px, pz), (qx, qz) in fronts["rays"]:
                    ax.plot([px * 1e3, qx * 1e3], [pz * 1e3, qz * 1e3], color="0.8", lw=0.5, ls=":")
                for t, px, pz in fronts["predicted"]:
                    if abs(t - s.t) < 1e-12:
                        ax.plot(px * 1e3, pz * 1e3, "o", mfc="none", mec="white", ms=5, mew=0.8)
                for t, px, pz in fronts["measured"].get(key, []):
                    if abs(t - s.t) < 1e-12:
                        ax.plot(px * 1e3, pz * 1e3, "x", color="red", ms=5, mew=1.0)
            ax.set_xlim(x1[0], x1[-1])
            ax.set_ylim(x3[-1], x3[0])
            ax.set_title(f"{key}  t = {s.t * 1e6:.1f} µs", fontsize=9)
            ax.tick_params(labelsize=7)
    how = ("dashed: the predicted qP front from the patch (white) and the qS front t·V(φ) from its centre "
           "(orange); dotted: the rays; o predicted, x measured qP front on each ray used") if fronts else \
        "dashed: Christoffel fronts t·V(φ) from the patch centre; white qP, orange qS"
    fig.suptitle(f"{title}  ({how})", fontsize=9)
    return _save(fig, path)


def front_errors_figure(fronts: dict, path: Path, title: str, target: float) -> Path:
    """The front check's reach errors against time, one panel per ray, one line per run (the
    reference black), with the measure's resolution (grey band) and the reference's target."""
    rays = list(fronts["reference"]["rays"])
    fig, axes = plt.subplots(1, len(rays), figsize=(3.4 * len(rays), 3.2), squeeze=False, sharey=True)
    for ax, ray in zip(axes[0], rays):
        ref_rows = fronts["reference"]["rays"][ray]["rows"]
        t = np.array([r["t"] for r in ref_rows]) * 1e6
        res = np.array([r["resolution_rel"] or 0.0 for r in ref_rows]) * 100
        if len(t):
            ax.fill_between(t, -res, res, color="0.85", label="resolution")
        ax.axhline(target * 100, color="0.5", ls="--", lw=0.8)
        ax.axhline(-target * 100, color="0.5", ls="--", lw=0.8, label=f"±{target:.1%}")
        variant_colours = iter(("tab:orange", "tab:brown", "tab:pink", "tab:olive", "tab:cyan"))
        for key, entry in fronts.items():
            rows = [r for r in entry["rays"].get(ray, {}).get("rows", []) if r["rel"] is not None]
            if rows:
                style = dict(color=COLOURS.get(key), lw=1.0, marker="o", ms=3)
                if key not in COLOURS:  # an MPS variant's run
                    style.update(color=next(variant_colours, None), ls="--")
                if key == "reference":
                    style.update(lw=1.8, alpha=0.7)
                ax.plot([r["t"] * 1e6 for r in rows], [r["rel"] * 100 for r in rows], label=key, **style)
        skipped = fronts["reference"]["rays"][ray]["skipped"]
        ax.set_title(f"{ray}° from x3" + (f" ({len(skipped)} left out)" if skipped else ""), fontsize=9)
        ax.set_xlabel("t (µs)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("reach error (% of the distance travelled)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, loc="center right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.86, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def difference_figure(runs: dict[str, RunResults], reference: str, path: Path, title: str) -> Path:
    """|u|(method) - |u|(reference) at the last snapshot time, on the common grid."""
    ref = runs[reference]
    others = [k for k, r in runs.items() if k != reference and r.snapshots]
    fig, axes = plt.subplots(1, max(1, len(others)), figsize=(4.2 * max(1, len(others)), 2.8), squeeze=False)
    s_ref = ref.snapshots[-1]
    x1, x3 = ref.snapshot_x1 * 1e3, ref.snapshot_x3 * 1e3
    scale = np.abs(s_ref.magnitude).max() or 1.0
    for ax, key in zip(axes[0], others):
        d = runs[key].snapshots[-1].magnitude - s_ref.magnitude
        im = ax.imshow(d / scale, extent=(x1[0], x1[-1], x3[-1], x3[0]), cmap="RdBu_r", vmin=-0.5,
                       vmax=0.5, aspect="equal", interpolation="nearest")
        ax.set_title(f"{key} − {reference}, t = {s_ref.t * 1e6:.1f} µs", fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8, label="/ max |u| of reference")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def speed_error_figure(points: list[dict], path: Path, title: str,
                       xlabel: str = "rel-L2 error at A (vector u)") -> Path:
    """Wall time against rel-L2 at A for every run in the cache, log-log, one colour a method and
    one marker and line style a series of it (e.g. the MPS variants)."""
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    styles = [("o", "-"), ("s", "--"), ("^", "-."), ("D", ":"), ("v", (0, (5, 1)))]
    seen: dict[str, int] = {}
    for method in sorted({p["method"] for p in points}):
        base = method.split(":")[0]
        marker, line = styles[seen.get(base, 0) % len(styles)]
        seen[base] = seen.get(base, 0) + 1
        pts = sorted((p for p in points if p["method"] == method), key=lambda p: -p["spacing"])
        ax.loglog([p["rel_l2"] for p in pts], [p["wall_time_s"] for p in pts], marker=marker, ls=line,
                  color=COLOURS.get(base), label=method)
        for p in pts:
            ax.annotate(p["label"], (p["rel_l2"], p["wall_time_s"]), fontsize=7,
                        textcoords="offset points", xytext=(3, 3))
    for level in (0.03, 0.01, 0.003):
        ax.axvline(level, color="grey", lw=0.6, ls=":")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("wall time (s)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def convergence_figure(rows: list[dict], order: float | None, path: Path, title: str,
                       series_key: str = "series") -> Path:
    """Error at A against spacing, log-log, with the fitted slope."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for name in sorted({r[series_key] for r in rows}):
        pts = sorted((r for r in rows if r[series_key] == name), key=lambda r: r["spacing"])
        h = np.array([p["spacing"] for p in pts])
        e = np.array([p["rel_l2"] for p in pts])
        order_note = f" (order {pts[0]['order']:.2f})" if pts[0].get("order") is not None else ""
        ax.loglog(h * 1e3, e, "o-", label=f"{name}{order_note}")
        if len(h) >= 2 and order is not None and name == rows[0][series_key]:
            ax.loglog(h * 1e3, e[-1] * (h / h[-1]) ** order, "k:", lw=0.8, label=f"slope {order:.2f}")
    ax.set_xlabel("spacing (mm)")
    ax.set_ylabel("rel-L2 at A")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def reference_diagnostics_figure(diag: dict, path: Path, title: str) -> Path:
    """Left: the signal's and the cross-check-minus-reference share of ||u|| per frequency band.
    Right: each level's norm relative to the mean of the two methods' extrapolated limits."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 3.8))
    bands = diag["bands"]
    labels = [f"{b['f_lo_hz'] / 1e6:g}–{b['f_hi_hz'] / 1e6:g}" if b["f_hi_hz"] else f"> {b['f_lo_hz'] / 1e6:g}"
              for b in bands]
    x = np.arange(len(bands))
    # Beside the signal and the gap: each method's last level difference (is it still moving there?)
    last = [(m, d["level_bands"][-1]) for m, d in diag["methods"].items() if d.get("level_bands")]
    width = 0.8 / (2 + len(last))
    at = lambda k: x - 0.4 + (k + 0.5) * width  # noqa: E731
    ax1.bar(at(0), [b["signal"] for b in bands], width, label="reference (share of its norm)", color="0.6")
    ax1.bar(at(1), [b["difference"] for b in bands], width, label="cross-check − reference",
            color=COLOURS["crosscheck"])
    for k, (m, pair) in enumerate(last):
        ax1.bar(at(2 + k), [b["difference"] for b in pair["bands"]], width, color=COLOURS.get(m), alpha=0.55,
                hatch="//", label=f"{m} {pair['spacings'][0] * 1e3:g} − {pair['spacings'][1] * 1e3:g} mm")
    ax1.set_yscale("log")
    ax1.set_xticks(x, labels)
    ax1.set_xlabel("frequency band (MHz)")
    ax1.set_ylabel("share of ||u|| (Parseval)")
    ax1.set_title(f"at {diag['receiver']}, by frequency")
    ax1.grid(alpha=0.3, axis="y")
    ax1.legend(fontsize=8)
    limits = [m["limits"]["norm"]["limit"] for m in diag["methods"].values() if m["limits"]["norm"]["limit"]]
    if limits:
        centre = float(np.mean(limits))
        for method, m in diag["methods"].items():
            h = [r["spacing"] * 1e3 for r in m["levels"]]
            ax2.plot(h, [r["norm"] / centre - 1 for r in m["levels"]], "o-", color=COLOURS.get(method),
                     label=f"{method} (order {m['limits']['norm']['order']:.2f})"
                     if m["limits"]["norm"]["order"] else method)
            lim = m["limits"]["norm"]["limit"]
            if lim:
                ax2.axhline(lim / centre - 1, color=COLOURS.get(method), ls=":", lw=1)
        ax2.axhline(0, color="black", lw=0.6)
        ax2.set_xscale("log")
        ax2.set_xlabel("spacing (mm)")
        ax2.set_ylabel("||u|| / limit − 1")
        ax2.set_title(f"norm of the history at {diag['receiver']} (dotted: each method's limit)")
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def compare_figure(truth: dict, windows: dict[str, float], runs: dict[str, RunResults], path: Path,
                   title: str) -> Path:
    """`./suite compare`: |u|, u1 and u3 of every input over the truth at each receiver, each row over
    its receiver's window (the seed's Fig. 2 in the first column)."""
    receivers = list(truth)
    fig, axes = plt.subplots(len(receivers), 3, figsize=(13, 3.0 * len(receivers)), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for row, name in enumerate(receivers):
        end = windows[name]
        for col, (label, fn) in enumerate(COMPONENTS):
            ax = axes[row][col]
            tr = truth[name]
            keep = tr.t <= end
            if label == "u1" and np.max(np.abs(tr.u1[keep])) <= 1e-9 * np.max(tr.magnitude[keep]):
                # zero in the truth (a receiver on the symmetry axis): a file's round-off, not drawn
                peak = max((float(np.max(np.abs(r.receivers[name].u1))) for r in runs.values()
                            if name in r.receivers), default=0.0)
                _zero_panel(ax, f"{label} at {name}", f"u1 = 0 in the truth\nlargest |u1| of the files: {peak:.1e} m")
                continue
            ax.plot(tr.t[keep] * 1e6, fn(tr)[keep] * 1e6, color="black", lw=2.2, alpha=0.45, label="truth")
            for i, (key, r) in enumerate(runs.items()):
                if name not in r.receivers:
                    continue
                a = r.receivers[name]
                keep = (a.t >= 0) & (a.t <= end)
                ax.plot(a.t[keep] * 1e6, fn(a)[keep] * 1e6, color=colours[i % len(colours)], lw=1.0, label=key)
            ax.set_title(f"{label} at {name} (until {end * 1e6:.2f} µs)", fontsize=10)
            _history_axis(ax, label)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)
