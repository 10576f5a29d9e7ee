"""A layout engine for figures that are one plain grid of 2D axes, measured once per tick update.

matplotlib's constrained layout measures every axes with ``get_tightbbox``: for axes that share their
time axis each measurement also updates the ticks of every sibling (to place the shared axis label), and
each spine updates its axis's ticks again, so a 3 x 3 grid updates its ticks about 230 times before the
draw updates them once more; that is about a third of the CPU time ``blucy simulate`` spends on its
figures. :class:`GridLayout` measures what sits outside each axes box directly: the tick labels
matplotlib will draw (one tick update per axis), the axis labels, the axis offset texts (``1e-3``) and
titles by their sizes and the rules matplotlib places them by, and the figure's suptitle; then it makes
room for them as constrained layout does (equal axes boxes per row and column, ``w_pad``/``h_pad``
around the decorations and at the figure's edges, ``wspace``/``hspace`` between axes). It measures and
places twice, because the new box sizes may change the ticks the locators choose.

A figure it does not model (3D axes, nested grid specs, width or height ratios, axes with a fixed aspect
that resize their box, twinned or colorbar axes) is handed to matplotlib's constrained layout, so every
figure is laid out by one of the two.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from matplotlib.layout_engine import ConstrainedLayoutEngine, LayoutEngine

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Text

__all__ = ["GridLayout"]


class GridLayout(LayoutEngine):
    """Lay out a figure's grid of axes so that no decoration overlaps another axes or leaves the figure.

    Parameters
    ----------
    w_pad, h_pad : float, optional
        Padding around each axes' decorations and at the figure's edges, in inches (constrained layout's
        defaults: 3 points).
    wspace, hspace : float, optional
        The least space between neighbouring axes' decorations, as a fraction of the figure's width
        (height), shared among the gaps (constrained layout's defaults).
    """

    _adjust_compatible = False
    _colorbar_gridspec = False

    def __init__(
        self, *, w_pad: float = 3 / 72, h_pad: float = 3 / 72, wspace: float = 0.02, hspace: float = 0.02
    ) -> None:
        super().__init__()
        self._pads = (w_pad, h_pad, wspace, hspace)

    def execute(self, fig: Figure) -> None:
        """Place the axes of ``fig`` (called by matplotlib at the start of each draw)."""
        grid = _plain_grid(fig)
        if grid is None:
            w_pad, h_pad, wspace, hspace = self._pads
            ConstrainedLayoutEngine(w_pad=w_pad, h_pad=h_pad, wspace=wspace, hspace=hspace).execute(fig)
            return
        renderer = fig.canvas.get_renderer()
        for _ in range(2):
            _place(fig, grid, renderer, self._pads)


def _plain_grid(fig: Figure) -> tuple[int, int, list[tuple[Axes, range, range]]] | None:
    """``(rows, columns, [(axes, its rows, its columns)])`` when ``fig`` is one plain grid, else ``None``."""
    axes = [ax for ax in fig.axes if ax.get_visible() and ax.get_in_layout()]
    if not axes or fig.subfigs:
        return None
    gridspec = None
    cells = []
    for ax in axes:
        spec = ax.get_subplotspec()
        if spec is None or ax.name != "rectilinear" or type(spec.get_gridspec()).__name__ != "GridSpec":
            return None
        if gridspec is None:
            gridspec = spec.get_gridspec()
        if spec.get_gridspec() is not gridspec:
            return None
        if ax.get_aspect() != "auto" and ax.get_adjustable() == "box":
            return None
        if ax.child_axes:
            return None
        cells.append((ax, spec.rowspan, spec.colspan))
    taken = [(r, c) for _, rs, cs in cells for r in rs for c in cs]
    if len(taken) != len(set(taken)):
        return None  # twinned axes, or axes on top of each other
    rows, cols = gridspec.get_geometry()
    if len(set(gridspec.get_width_ratios())) > 1 or len(set(gridspec.get_height_ratios())) > 1:
        return None
    return rows, cols, cells


def _extent(text: Text, renderer: object) -> tuple[float, float]:
    """Width and height in pixels of a visible, non-empty ``text`` (``(0, 0)`` otherwise)."""
    if not text.get_visible() or not text.get_text():
        return 0.0, 0.0
    box = text.get_window_extent(renderer)
    return box.width, box.height


def _decorations(ax: Axes, renderer: object, dpi: float) -> tuple[float, float, float, float]:
    """How far (pixels) what matplotlib draws around ``ax`` reaches beyond its box: left, bottom, right, top.

    The tick labels are measured where they are (one tick update per axis, which the draw reuses); the
    axis labels, offset texts and title by their sizes, at the places matplotlib's draw gives them: the
    y label ``labelpad`` left of the y tick labels, the x label ``labelpad`` below the x tick labels, the
    x offset text ``OFFSETTEXTPAD`` below them, the y offset text ``OFFSETTEXTPAD`` above the box, the
    title its pad above the box or the y offset text.
    """
    box = ax.get_window_extent(renderer)
    x0, y0, x1, y1 = box.x0, box.y0, box.x1, box.y1
    # Tick labels (ticks are "out" by default: the labels' boxes already sit beyond the tick marks). The
    # locator's ticks just outside the view are not drawn: a label counts if its tick is within the box.
    for axis, along in ((ax.xaxis, 0), (ax.yaxis, 1)):
        lo, hi = (box.x0, box.x1) if along == 0 else (box.y0, box.y1)
        slack = 1e-6 * (hi - lo) + 1e-9
        for label in axis.get_majorticklabels():
            if not label.get_text():
                continue
            b = label.get_window_extent(renderer)
            at = (b.x0 + b.x1) / 2 if along == 0 else (b.y0 + b.y1) / 2
            if lo - slack - 1 <= at <= hi + slack + 1:
                x0, y0, x1, y1 = min(x0, b.x0), min(y0, b.y0), max(x1, b.x1), max(y1, b.y1)
    left, bottom, right, top = x0, y0, x1, y1
    # Tick marks drawn out of the box reach beyond it on sides without tick labels too.
    for axis, (low, high) in ((ax.xaxis, ("bottom", "top")), (ax.yaxis, ("left", "right"))):
        ticks = axis.get_major_ticks()
        if not ticks:
            continue
        tick = ticks[0]
        out = {"out": 1.0, "inout": 0.5}.get(tick.get_tickdir(), 0.0)
        reach = out * tick.tick1line.get_markersize() * dpi / 72
        for side, line in ((low, tick.tick1line), (high, tick.tick2line)):
            if reach and line.get_visible():
                if side == "bottom":
                    bottom = min(bottom, box.y0 - reach)
                elif side == "top":
                    top = max(top, box.y1 + reach)
                elif side == "left":
                    left = min(left, box.x0 - reach)
                else:
                    right = max(right, box.x1 + reach)
    xaxis, yaxis = ax.xaxis, ax.yaxis
    for axis in (xaxis, yaxis):  # as the draw sets it (after the tick update above)
        axis.offsetText.set_text(axis.get_major_formatter().get_offset())
    w, _ = _extent(yaxis.label, renderer)
    if w:
        pad = yaxis.labelpad * dpi / 72
        if yaxis.get_label_position() == "left":
            left = min(left, x0 - pad - w)
        else:
            right = max(right, x1 + pad + w)
    _, h = _extent(xaxis.label, renderer)
    below = y0
    if h:
        pad = xaxis.labelpad * dpi / 72
        if xaxis.get_label_position() == "bottom":
            below = y0 - pad - h
        else:
            top = max(top, y1 + pad + h)
    _, h = _extent(xaxis.offsetText, renderer)
    if h:
        below = min(below, y0 - xaxis.OFFSETTEXTPAD * dpi / 72 - h)
    bottom = min(bottom, below)

    roof = box.y1
    _, h = _extent(yaxis.offsetText, renderer)
    if h:
        roof = max(roof, box.y1 + yaxis.OFFSETTEXTPAD * dpi / 72 + h)
    top = max(top, roof)
    # The centre title, and the left and right ones matplotlib keeps beside it.
    for title in (ax.title, getattr(ax, "_left_title", None), getattr(ax, "_right_title", None)):
        _, h = _extent(title, renderer) if title is not None else (0.0, 0.0)
        if h:
            pad = ax.titleOffsetTrans.get_matrix()[1, 2]
            top = max(top, max(roof, y1) + pad + h)
    return box.x0 - left, box.y0 - bottom, right - box.x1, top - box.y1


def _place(
    fig: Figure,
    grid: tuple[int, int, list[tuple[Axes, range, range]]],
    renderer: object,
    pads: tuple[float, float, float, float],
) -> None:
    """One measure-and-place pass: equal boxes, each column (row) as wide as its decorations need."""
    rows, cols, cells = grid
    w_pad, h_pad, wspace, hspace = pads
    width, height = fig.get_size_inches() * fig.dpi
    wp, hp = w_pad * fig.dpi, h_pad * fig.dpi
    left = [0.0] * cols
    right = [0.0] * cols
    bottom = [0.0] * rows
    top = [0.0] * rows
    for ax, rs, cs in cells:
        lft, btm, rgt, tp = _decorations(ax, renderer, fig.dpi)
        left[cs.start] = max(left[cs.start], lft + wp)
        right[cs.stop - 1] = max(right[cs.stop - 1], rgt + wp)
        top[rs.start] = max(top[rs.start], tp + hp)
        bottom[rs.stop - 1] = max(bottom[rs.stop - 1], btm + hp)
    # Between two neighbours, at least the shared space (wspace of the width spread over the gaps).
    gap_w = wspace * width / (cols - 1) if cols > 1 else 0.0
    gap_h = hspace * height / (rows - 1) if rows > 1 else 0.0
    for c in range(cols - 1):
        short = gap_w - (right[c] + left[c + 1])
        if short > 0:
            right[c] += short / 2
            left[c + 1] += short / 2
    for r in range(rows - 1):
        short = gap_h - (bottom[r] + top[r + 1])
        if short > 0:
            bottom[r] += short / 2
            top[r + 1] += short / 2

    roof = hp
    suptitle = getattr(fig, "_suptitle", None)
    if suptitle is not None and suptitle.get_in_layout():
        _, h = _extent(suptitle, renderer)
        if h:
            suptitle.set_y(1.0 - hp / height)
            suptitle.set_verticalalignment("top")
            roof += h + hp

    inner_w = (width - 2 * wp - sum(left) - sum(right)) / cols
    inner_h = (height - hp - roof - sum(bottom) - sum(top)) / rows
    if inner_w <= 0 or inner_h <= 0:
        return  # no room: leave the axes where they are, as constrained layout does (it warns)
    xs = []
    x = wp
    for c in range(cols):
        x += left[c]
        xs.append(x)
        x += inner_w + right[c]
    ys = []
    y = height - roof
    for r in range(rows):
        y -= top[r]
        ys.append(y)  # the top of row r's box
        y -= inner_h + bottom[r]
    for ax, rs, cs in cells:
        x0 = xs[cs.start]
        x1 = xs[cs.stop - 1] + inner_w
        y1 = ys[rs.start]
        y0 = ys[rs.stop - 1] - inner_h
        ax.set_position([x0 / width, y0 / height, (x1 - x0) / width, (y1 - y0) / height])
        ax.set_in_layout(True)  # set_position takes an axes out of the layout; this one is placed by it
