"""Figures of a sweep (matplotlib's object API): heat maps, lines, strip plots.

:func:`write_figures` draws every entry of the sweep file's ``figures:`` into
``DIR/fig<k>_<kind>_<metric>.png`` and returns, per figure, its file, a caption
and what the report says about its boundary (threshold crossings). Cells and
points of failed runs (no value) are marked "x", runs that never settled
(infinite values) "inf"; neither is coloured as if it were a number.
"""

import math
from pathlib import Path
from typing import Dict, List

import numpy as np
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure

from ej_drake.sweep.metrics import METRICS
from ej_drake.sweep.spec import HeatMap, Lines, Strip

_REDUCE = {"max": np.max, "min": np.min, "mean": np.mean, "median": np.median}


def _label(loaded, path: str) -> str:
    a = loaded.axis(path)
    name = a.label or a.path
    return f"{name} ({a.unit})" if a.unit else name


def _metric_label(name: str) -> str:
    unit = METRICS[name].unit
    return f"{name} ({unit})" if unit else name


def _value(row, metric):
    v = row.get(metric)
    if v is None:
        return math.nan
    return float(v)


def _reduce(values, how: str) -> float:
    """Combine a cell's values (NaN: no value, ignored; inf stays inf)."""
    vals = np.array([v for v in values if not math.isnan(v)], float)
    if vals.size == 0:
        return math.nan
    return float(_REDUCE[how](vals))


def _cases(loaded, rows, *paths) -> List[str]:
    labels = [c.label for c in loaded.spec.cases] or [""]
    out = []
    for label in labels:
        sub = [r for r in rows if r["case"] == label]
        if sub and all(r.get(p) is not None and not math.isnan(r[p]) for r in sub for p in paths):
            out.append(label)
    return out


def _ticks(ax, values, which: str) -> None:
    idx = np.arange(len(values))
    step = max(1, int(math.ceil(len(values) / 8)))
    labels = [f"{v:.3g}" for v in values]
    if which == "x":
        ax.set_xticks(idx[::step], labels[::step])
    else:
        ax.set_yticks(idx[::step], labels[::step])


def _norm(values, log: bool):
    finite = np.array([v for v in values if np.isfinite(v)], float)
    if log:
        pos = finite[finite > 0]
        if pos.size:
            lo, hi = pos.min(), pos.max()
            return LogNorm(lo, hi if hi > lo else lo * 10)
    if finite.size:
        lo, hi = finite.min(), finite.max()
        return Normalize(lo, hi if hi > lo else lo + 1)
    return Normalize(0, 1)


def heat_map(loaded, rows, spec: HeatMap, path: Path) -> dict:
    cases = _cases(loaded, rows, spec.x, spec.y)
    mc = loaded.spec.sample is not None
    n = max(len(cases), 1)
    fig = Figure(figsize=(3.6 * n + 1.4, 3.6), layout="constrained")
    axes = fig.subplots(1, n, squeeze=False)[0]
    grids, allv = {}, []
    for label in cases:
        sub = [r for r in rows if r["case"] == label]
        xs = sorted({r[spec.x] for r in sub})
        ys = sorted({r[spec.y] for r in sub})
        Z = np.full((len(ys), len(xs)), math.nan)
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                cell = [_value(r, spec.metric) for r in sub if r[spec.x] == x and r[spec.y] == y]
                Z[i, j] = _reduce(cell, spec.reduce) if cell else math.nan
        grids[label] = (xs, ys, Z, sub)
        allv += list(Z.ravel()) if not mc else [_value(r, spec.metric) for r in sub]
    norm = _norm(allv, spec.log)
    mappable, boundary = None, {}
    for ax, label in zip(axes, cases):
        xs, ys, Z, sub = grids[label]
        if mc:
            px = np.array([r[spec.x] for r in sub])
            py = np.array([r[spec.y] for r in sub])
            pv = np.array([_value(r, spec.metric) for r in sub])
            ok = np.isfinite(pv)
            mappable = ax.scatter(px[ok], py[ok], c=pv[ok], norm=norm, cmap="viridis", s=18)
            ax.scatter(px[~ok], py[~ok], marker="x", c="k", s=18)
            if spec.threshold is not None and ok.sum() >= 3:
                try:
                    ax.tricontour(
                        px[ok], py[ok], pv[ok], levels=[spec.threshold], colors="r", linewidths=1.5
                    )
                except (ValueError, RuntimeError):  # degenerate triangulation
                    pass
                boundary[label] = (int((pv[ok] > spec.threshold).sum()), int(ok.sum()))
            ax.set_xlabel(_label(loaded, spec.x))
        else:
            masked = np.ma.masked_invalid(Z)
            mappable = ax.pcolormesh(
                np.arange(len(xs) + 1) - 0.5,
                np.arange(len(ys) + 1) - 0.5,
                masked,
                norm=norm,
                cmap="viridis",
                shading="flat",
            )
            for i in range(len(ys)):
                for j in range(len(xs)):
                    if math.isnan(Z[i, j]):
                        ax.text(j, i, "x", ha="center", va="center", color="k", fontsize=8)
                    elif math.isinf(Z[i, j]):
                        ax.text(j, i, "inf", ha="center", va="center", color="k", fontsize=7)
            if spec.threshold is not None:
                _boundary_line(ax, Z, spec.threshold)
                valid = ~np.isnan(Z)
                boundary[label] = (int((Z[valid] > spec.threshold).sum()), int(valid.sum()))
            _ticks(ax, xs, "x")
            _ticks(ax, ys, "y")
            ax.set_xlabel(_label(loaded, spec.x))
        ax.set_title(label or loaded.title, fontsize=9)
    if len(axes):
        axes[0].set_ylabel(_label(loaded, spec.y))
    if mappable is not None:
        fig.colorbar(mappable, ax=list(axes), label=_metric_label(spec.metric))
    fig.savefig(path, dpi=110)
    caption = (
        f"{spec.metric} ({spec.reduce} over the other axes) over {spec.x} x {spec.y}"
        + (f"; line: {spec.metric} = {spec.threshold:g}" if spec.threshold is not None else "")
        + "; x: no value (failed), inf: never settled"
    )
    return {
        "file": path.name,
        "caption": caption,
        "boundary": boundary,
        "kind": "heat map",
        "metric": spec.metric,
        "threshold": spec.threshold,
    }


def _boundary_line(ax, Z, threshold: float) -> None:
    """The threshold contour on the cell grid (inf counts as above, NaN as a gap)."""
    if Z.shape[0] < 2 or Z.shape[1] < 2:
        return
    finite = Z[np.isfinite(Z)]
    big = (finite.max() if finite.size else threshold) * 10 + abs(threshold) + 1
    Zc = np.where(np.isposinf(Z), big, Z)
    Zc = np.ma.masked_invalid(Zc)
    if Zc.count() and Zc.min() < threshold < Zc.max():
        ax.contour(
            np.arange(Z.shape[1]),
            np.arange(Z.shape[0]),
            Zc,
            levels=[threshold],
            colors="r",
            linewidths=2,
        )


def _crossing(xs, ys, threshold, log_x):
    for (x0, y0), (x1, y1) in zip(zip(xs, ys), zip(xs[1:], ys[1:])):
        if not (np.isfinite(y0) and np.isfinite(y1)):
            continue
        if (y0 - threshold) * (y1 - threshold) <= 0 and y0 != y1:
            f = (threshold - y0) / (y1 - y0)
            if log_x and x0 > 0 and x1 > 0:
                return float(math.exp(math.log(x0) + f * (math.log(x1) - math.log(x0))))
            return float(x0 + f * (x1 - x0))
    return None


def lines(loaded, rows, spec: Lines, path: Path) -> dict:
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.subplots()
    crossings, failed_x, colors, crossings_style = {}, [], {}, []
    for label in _cases(loaded, rows, spec.x):
        sub = [r for r in rows if r["case"] == label]
        has_series = spec.series and all(
            r.get(spec.series) is not None and not math.isnan(r[spec.series]) for r in sub
        )
        series = sorted({r[spec.series] for r in sub}) if has_series else [None]
        for s in series:
            ss = [r for r in sub if s is None or r[spec.series] == s]
            xs = sorted({r[spec.x] for r in ss})
            ys = [
                _reduce([_value(r, spec.metric) for r in ss if r[spec.x] == x], spec.reduce)
                for x in xs
            ]
            name = (
                " ".join(
                    p
                    for p in (
                        label,
                        ""
                        if s is None
                        else f"{loaded.axis(spec.series).label or spec.series} = {s:.3g}",
                    )
                    if p
                )
                or spec.metric
            )
            y = np.array(ys, float)
            k = len(crossings_style)
            (line,) = ax.plot(
                xs,
                np.where(np.isfinite(y), y, np.nan),
                marker="osD^v"[k % 5],
                ms=4,
                ls=("-", "--", "-.", ":")[k % 4],
                label=name,
            )
            crossings_style.append(line.get_color())
            failed_x += [x for x, v in zip(xs, ys) if math.isnan(v)]
            if spec.threshold is not None:
                crossings[name] = _crossing(xs, ys, spec.threshold, spec.log_x)
                colors[name] = line.get_color()
    if spec.threshold is not None:
        ax.axhline(spec.threshold, color="r", ls="--", lw=1, label=f"{spec.threshold:g}")
        for name, x in crossings.items():
            if x is not None:
                ax.axvline(x, color=colors[name], ls=":", lw=1)
    if failed_x:
        ax.plot(
            failed_x,
            [0.02] * len(failed_x),
            "kx",
            transform=ax.get_xaxis_transform(),
            label="failed (no value)",
        )
    if spec.log_x:
        ax.set_xscale("log")
    if spec.log_y:
        ax.set_yscale("log")
    ax.set_xlabel(_label(loaded, spec.x))
    ax.set_ylabel(_metric_label(spec.metric))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=110)
    caption = (
        f"{spec.metric} ({spec.reduce}) against {spec.x}"
        + (
            f"; dashed: {spec.threshold:g}, dotted: where each line crosses it"
            if spec.threshold is not None
            else ""
        )
        + ("; x at the bottom: failed points" if failed_x else "")
    )
    return {
        "file": path.name,
        "caption": caption,
        "crossings": crossings,
        "kind": "lines",
        "metric": spec.metric,
        "threshold": spec.threshold,
    }


def strip(loaded, rows, spec: Strip, path: Path) -> dict:
    sel = [
        r
        for r in rows
        if all(
            r.get(k) is not None and abs(r[k] - v) <= 1e-12 * max(1, abs(v))
            for k, v in spec.where.items()
        )
    ]
    cases = _cases(loaded, sel, *([spec.x] if spec.x else []))
    xs = sorted({r[spec.x] for r in sel if r["case"] in cases}) if spec.x else [None]
    fig = Figure(
        figsize=(min(10.0, max(5.0, 0.6 * len(xs) * max(len(cases), 1) + 2)), 4.0),
        layout="constrained",
    )
    ax = fig.subplots()
    rng = np.random.default_rng(0)
    width = 0.8 / max(len(cases), 1)
    dropped = 0
    for k, label in enumerate(cases):
        color = f"C{k}"
        for j, x in enumerate(xs):
            vals = np.array(
                [
                    _value(r, spec.metric)
                    for r in sel
                    if r["case"] == label and (x is None or r[spec.x] == x)
                ],
                float,
            )
            ok = vals[np.isfinite(vals)]
            dropped += vals.size - ok.size
            if not ok.size:
                continue
            pos = j + (k - (len(cases) - 1) / 2) * width
            ax.boxplot(
                [ok],
                positions=[pos],
                widths=width * 0.8,
                showfliers=False,
                medianprops={"color": color},
                boxprops={"color": color},
                whiskerprops={"color": color},
                capprops={"color": color},
            )
            ax.scatter(
                pos + rng.uniform(-width / 4, width / 4, ok.size),
                ok,
                s=10,
                color=color,
                alpha=0.7,
                label=label if j == 0 else None,
            )
    ax.set_xticks(range(len(xs)), [f"{x:.3g}" for x in xs] if spec.x else [""])
    if spec.x:
        ax.set_xlabel(_label(loaded, spec.x))
    ax.set_ylabel(_metric_label(spec.metric))
    if spec.log:
        ax.set_yscale("log")
    if any(cases):
        ax.legend(fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    fig.savefig(path, dpi=110)
    where = ", ".join(f"{k} = {v:g}" for k, v in spec.where.items())
    caption = (
        f"{spec.metric} of every point"
        + (f" with {where}" if where else "")
        + (f", spread over {spec.over}" if spec.over else "")
        + (f"; {dropped} point(s) without a finite value not drawn" if dropped else "")
    )
    return {
        "file": path.name,
        "caption": caption,
        "kind": "strip",
        "metric": spec.metric,
        "threshold": None,
    }


def write_figures(loaded, table, out: Path) -> List[Dict]:
    """Draw the sweep's figures from its table into ``out``; one dict per figure
    (file, caption, kind, metric, threshold, and boundary or crossings)."""
    rows = table.to_pylist()
    drawn = []
    for k, spec in enumerate(loaded.spec.figures):
        kind = {HeatMap: "heatmap", Lines: "lines", Strip: "strip"}[type(spec)]
        path = Path(out) / f"fig{k + 1}_{kind}_{spec.metric}.png"
        fn = {HeatMap: heat_map, Lines: lines, Strip: strip}[type(spec)]
        drawn.append(fn(loaded, rows, spec, path))
    return drawn
