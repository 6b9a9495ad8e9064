"""A small report builder: the same blocks written as Markdown and as self-contained HTML
(images embedded as data URIs, no script, a content-security policy that forbids any
network request), so a report can be read offline in a browser.

Figures and tables are numbered in order; each has a caption that states what to conclude.
Sections (level-2 headings) make the table of contents. Text columns of a table are
left-aligned, numeric columns right-aligned; wide tables scroll inside their box on a narrow
screen.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path

_NUMBER = re.compile(r"^([<>~] ?)?x?[-+]?(\d[\d.,]*(e[-+]?\d+)?|inf|nan)"
                     r"( ?(%|deg|us|ms|s|x))?( \[[^\]]*\])?$", re.I)
#: Cells that neither make a column numeric nor stop it from being so.
_NEUTRAL = {"best", "smallest", "-", "n/a"}


@dataclass
class Report:
    """A report being built: headings, paragraphs, figures and tables, in order.

    Examples
    --------
    >>> rep = Report("demo")
    >>> rep.heading("Results")
    's-results'
    >>> rep.table(["sensor", "p90 (deg)"], [["theta3A", 0.05]], caption="Accuracy")
    1
    >>> print(rep.to_markdown(Path(".")).splitlines()[0])
    # demo
    """
    title: str
    blocks: list[tuple] = field(default_factory=list)
    n_figures: int = 0
    n_tables: int = 0

    def heading(self, text: str, level: int = 2) -> str:
        """Add a heading; returns its anchor id.

        Examples
        --------
        >>> Report("r").heading("Accuracy & speed")
        's-accuracy-speed'
        """
        anchor = "s-" + re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:48]
        self.blocks.append(("h", level, text, anchor))
        return anchor

    def para(self, text: str) -> None:
        """Add a paragraph (the Markdown subset of :func:`_inline`).

        Examples
        --------
        >>> rep = Report("r")
        >>> rep.para("The closed form is *exact*.")
        >>> rep.blocks
        [('p', 'The closed form is *exact*.')]
        """
        self.blocks.append(("p", text))

    def next_figure(self) -> int:
        """The number the next :meth:`image` will get (to refer to it before it comes).

        Examples
        --------
        >>> rep = Report("r")
        >>> rep.next_figure()
        1
        """
        return self.n_figures + 1

    def next_table(self) -> int:
        """The number the next captioned :meth:`table` will get.

        Examples
        --------
        >>> rep = Report("r")
        >>> rep.table(["a"], [[1]], caption="One row")
        1
        >>> rep.next_table()
        2
        """
        return self.n_tables + 1

    def image(self, path: Path, caption: str, alt: str | None = None) -> int:
        """Add a figure; returns its number. ``caption`` says what to conclude from it.

        Examples
        --------
        >>> rep = Report("r")
        >>> rep.image(Path("fig.png"), "The paper's Fig. 5: the **error** grows. Blue: MLE [x].")
        1
        >>> rep.blocks[0][4]  # the alt text: the whole caption, as plain text
        "The paper's Fig. 5: the error grows. Blue: MLE (x)."
        """
        self.n_figures += 1
        if alt is None:  # the whole caption as plain text (no brackets: they end a Markdown alt)
            alt = re.sub(r"\*\*|`", "", caption).replace("[", "(").replace("]", ")")
        self.blocks.append(("img", Path(path), caption, self.n_figures, alt))
        return self.n_figures

    def table(self, header: list[str], rows: list[list], caption: str | None = None) -> int:
        """Add a table (numbered when it has a caption); returns its number or 0.

        Examples
        --------
        >>> rep = Report("r")
        >>> rep.table(["sensor", "sigma (deg)"], [["theta2A", 0.04], ["theta3A", 0.05]])
        0
        >>> print(rep.to_markdown(Path(".")).splitlines()[-1])
        | theta3A | 0.05 |
        """
        number = 0
        if caption:
            self.n_tables += 1
            number = self.n_tables
        self.blocks.append(("table", header, [[_cell(c) for c in r] for r in rows], caption,
                            number))
        return number

    def _toc(self) -> list[tuple[str, str]]:
        return [(b[2], b[3]) for b in self.blocks if b[0] == "h" and b[1] == 2]

    def to_markdown(self, base: Path) -> str:
        """The report as Markdown; image paths relative to ``base``.

        Examples
        --------
        >>> rep = Report("r")
        >>> rep.heading("Setup")
        's-setup'
        >>> rep.para("Two sensors.")
        >>> print(rep.to_markdown(Path(".")))  # doctest: +NORMALIZE_WHITESPACE
        # r
        ...
        """
        out = [f"# {self.title}", ""]
        toc = self._toc()
        if toc:
            out += ["**Contents**", ""] + [f"- [{t}](#{a})" for t, a in toc] + [""]
        for b in self.blocks:
            if b[0] == "h":
                out += [f'<a id="{b[3]}"></a>', "", "#" * b[1] + " " + b[2], ""]
            elif b[0] == "p":
                out += [b[1], ""]
            elif b[0] == "img":
                out += [f"![{b[4]}]({b[1].relative_to(base).as_posix()})", "",
                        f"**Figure {b[3]}.** {b[2]}", ""]
            else:
                if b[3]:
                    out += [f"**Table {b[4]}.** {b[3]}", ""]
                out.append("| " + " | ".join(b[1]) + " |")
                out.append("|" + "".join("---:|" if a else "---|" for a in _numeric(b[2],
                                                                                       len(b[1]))))
                out += ["| " + " | ".join(r) + " |" for r in b[2]]
                out.append("")
        return "\n".join(out)

    def to_html(self) -> str:
        """The report as one self-contained HTML page (images embedded, no script).

        Examples
        --------
        >>> rep = Report("r")
        >>> rep.para("Offline: no script.")
        >>> page = rep.to_html()
        >>> page.startswith("<!DOCTYPE html>"), "<script" in page
        (True, False)
        """
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        toc = self._toc()
        if toc:
            items = "".join(f'<li><a href="#{a}">{html.escape(t)}</a></li>' for t, a in toc)
            body.append(f'<nav id="toc"><h2 class="toc">Contents</h2><ul>{items}</ul></nav>')
        for b in self.blocks:
            if b[0] == "h":
                body.append(f'<h{b[1]} id="{b[3]}">{html.escape(b[2])}</h{b[1]}>')
            elif b[0] == "p":
                body.append(f"<p>{_inline(b[1])}</p>")
            elif b[0] == "img":
                data = base64.b64encode(b[1].read_bytes()).decode()
                n = b[3]
                body.append(f'<figure id="fig-{n}"><a class="zoom" href="#fig-{n}" '
                            f'title="enlarge"><img src="data:image/png;base64,{data}" '
                            f'alt="{html.escape(b[4])}"></a>'
                            f'<a class="close" href="#fig-{n}-back">close</a>'
                            f'<figcaption id="fig-{n}-back"><b>Figure {n}.</b> '
                            f"{_inline(b[2])} <span class=\"hint\">(Click the figure to "
                            "enlarge it.)</span></figcaption></figure>")
            else:
                numeric = _numeric(b[2], len(b[1]))
                head = "".join(f'<th class="{"n" if a else "t"}">{html.escape(h)}</th>'
                               for h, a in zip(b[1], numeric, strict=False))
                rows = "".join("<tr>" + "".join(
                    f'<td class="{"n" if a else "t"}">{_cell_html(c)}</td>'
                    for c, a in zip(r, numeric, strict=False)) + "</tr>" for r in b[2])
                cap = (f'<p class="tcap" id="tab-{b[4]}"><b>Table {b[4]}.</b> '
                       f"{_inline(b[3])}</p>" if b[3] else "")
                body.append(f'{cap}<div class="tw"><table><thead><tr>{head}</tr></thead>'
                            f"<tbody>{rows}</tbody></table></div>")
        style = ("body{font-family:sans-serif;max-width:68rem;margin:1.5rem auto;padding:0 1rem;"
                 "line-height:1.5;color:#222}img{max-width:100%;height:auto}"
                 "figure{margin:1.2rem 0}figcaption{font-size:.92em;color:#333;margin-top:.3rem}"
                 "a.zoom{cursor:zoom-in;display:block}a.close{display:none}"
                 ".hint{color:#666;font-size:.9em}"
                 "figure:target{position:fixed;top:0;left:0;right:0;bottom:0;margin:0;"
                 "z-index:9;background:#fff;overflow:auto;padding:2.2rem .5rem .5rem}"
                 "figure:target img{max-width:none;width:auto}"
                 "figure:target a.zoom{cursor:default}"
                 "figure:target a.close{display:block;position:fixed;top:.4rem;right:.8rem;"
                 "background:#222;color:#fff;padding:.2rem .7rem;border-radius:.3rem}"
                 "figure:target figcaption{max-width:68rem}"
                 ".tw{overflow-x:auto;margin:1rem 0}table{border-collapse:collapse;"
                 "font-size:.88em}p.tcap{font-size:.9em;margin:1.2rem 0 .3rem}"
                 "td,th{border:1px solid #ccc;padding:.25rem .5rem;"
                 "vertical-align:top}td.t,th.t{text-align:left}td.n,th.n{text-align:right}"
                 ".ci{white-space:nowrap;display:inline-block}th{background:#f3f3f3}"
                 "code{background:#f3f3f3;"
                 "padding:0 .2rem}nav#toc{background:#f7f7f7;border:1px solid #ddd;"
                 "padding:.2rem 1rem;margin:1rem 0}h2.toc{font-size:1.1em;margin:.5rem 0}"
                 "@media (max-width:700px){body{font-size:15px;padding:0 .5rem}"
                 "table{font-size:.8em}td,th{padding:.2rem .3rem}}")
        csp = ("default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
               "script-src 'none'")
        return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
                f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
                f"<meta http-equiv='Content-Security-Policy' content=\"{csp}\">"
                f"<title>{html.escape(self.title)}</title><style>{style}</style></head><body>"
                + "\n".join(body) + "</body></html>")

    def write(self, out_dir: Path) -> tuple[Path, Path]:
        """Write ``report.md`` and ``report.html`` into ``out_dir``; returns both paths.

        Examples
        --------
        >>> import tempfile
        >>> rep = Report("r")
        >>> rep.para("Saved.")
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     md, page = rep.write(Path(tmp))
        ...     print(md.name, page.name, page.exists())
        report.md report.html True
        """
        md = out_dir / "report.md"
        md.write_text(self.to_markdown(out_dir))
        page = out_dir / "report.html"
        page.write_text(self.to_html())
        return md, page


def _numeric(rows: list[list[str]], n_cols: int) -> list[bool]:
    """A column is numeric when every non-empty cell of it looks like a number."""
    out = []
    for j in range(n_cols):
        cells = [r[j].replace("**", "").strip() for r in rows if j < len(r) and r[j].strip()
                 and r[j].strip() not in _NEUTRAL]
        out.append(bool(cells) and all(_NUMBER.match(c) for c in cells))
    return out


def _cell_html(text: str) -> str:
    """A table cell: an interval "[lo, hi]" is kept on one line, but may wrap below its
    value on a narrow screen."""
    return re.sub(r" (\[[^\]]*\])", r' <span class="ci">\1</span>', _inline(text))


def _cell(c) -> str:
    if isinstance(c, float):
        return f"{c:.4g}"
    return str(c)


def _inline(text: str) -> str:
    """Escape, then render `code` spans, **bold** and *italic* of the Markdown we write."""
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    t = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)
    return re.sub(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])", r"<i>\1</i>", t)
