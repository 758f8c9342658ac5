"""The report's figures as inline SVG: text stays text (searchable, measurable in a browser),
sized so that the page shows them at their own size.

:data:`PAGE_RC` sets the figures' type sizes (points at the figure's own size; the smallest,
:data:`MIN_FONT_PT`, is the legends' and the tick labels'); :data:`MAX_WIDTH_IN` is the widest
a figure may be for the page's column (``max-width:1200px``, 1 em padding each side: 1168 CSS
px, 876 pt) to show it at its own size, so those points are the page's points. A narrower
window scales the figures down with the text (``max-width:100%``).
"""

from __future__ import annotations

import html
import io
import re
from typing import Any

#: The page's column width for figures (inches at 72 pt per inch; 1168 CSS px).
MAX_WIDTH_IN = 876 / 72
#: The smallest type on a figure (points at the figure's size on the page).
MIN_FONT_PT = 9.5
#: matplotlib settings of every report figure (type sizes in points).
PAGE_RC = {
    "font.size": 10.0,
    "axes.titlesize": 10.5,
    "axes.labelsize": 10.0,
    "legend.fontsize": MIN_FONT_PT,
    "xtick.labelsize": MIN_FONT_PT,
    "ytick.labelsize": MIN_FONT_PT,
    "figure.titlesize": 11.0,
}
#: The SVG writer's settings: text as ``<text>`` elements, ids the same on every run.
SVG_RC = {"svg.fonttype": "none", "svg.hashsalt": "rcmcal-report"}


def page_style() -> Any:
    """A context in which report figures are made (``with page_style(): ...``)."""
    import matplotlib

    return matplotlib.rc_context(PAGE_RC)


#: matplotlib's own ids (``figure_1``, ``patch_3``, a clip path's ``p1a2b...``) and the
#: references to them; the report's ids (``summary-bar-before-0``) hold a hyphen.
_OWN_ID = re.compile(r'(id="|url\(#|href="#)([A-Za-z_][\w.]*)(?=[")])')


def figure_svg(fig: Any, label: str, key: str) -> str:
    """``fig`` as an inline ``<svg class='figure'>`` element (no XML prolog), its accessible
    name ``label``; its ``width``/``height`` are its own size in points. matplotlib's ids
    are prefixed with ``key`` (unique on the page), so that the page's figures share none."""
    import matplotlib

    buffer = io.StringIO()
    with matplotlib.rc_context(SVG_RC):
        fig.savefig(buffer, format="svg", bbox_inches="tight", metadata={"Date": None})
    text = buffer.getvalue()
    text = _OWN_ID.sub(lambda m: f"{m.group(1)}{key}-{m.group(2)}", text[text.index("<svg") :])
    name = html.escape(label, quote=True)
    return text.replace("<svg ", f"<svg class='figure' role='img' aria-label='{name}' ", 1)
