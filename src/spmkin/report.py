"""A small report builder: the same blocks written as Markdown and as self-contained HTML
(images embedded), so a report can be read offline in a browser."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Report:
    title: str
    blocks: list[tuple] = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("h", level, text))

    def para(self, text: str) -> None:
        self.blocks.append(("p", text))

    def image(self, path: Path, caption: str) -> None:
        self.blocks.append(("img", Path(path), caption))

    def table(self, header: list[str], rows: list[list]) -> None:
        self.blocks.append(("table", header, [[_cell(c) for c in r] for r in rows]))

    def to_markdown(self, base: Path) -> str:
        out = [f"# {self.title}", ""]
        for b in self.blocks:
            if b[0] == "h":
                out += ["#" * b[1] + " " + b[2], ""]
            elif b[0] == "p":
                out += [b[1], ""]
            elif b[0] == "img":
                out += [f"![{b[2]}]({b[1].relative_to(base).as_posix()})", "", f"*{b[2]}*", ""]
            else:
                out.append("| " + " | ".join(b[1]) + " |")
                out.append("|" + "---|" * len(b[1]))
                out += ["| " + " | ".join(r) + " |" for r in b[2]]
                out.append("")
        return "\n".join(out)

    def to_html(self) -> str:
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        for b in self.blocks:
            if b[0] == "h":
                body.append(f"<h{b[1]}>{html.escape(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                body.append(f"<p>{_inline(b[1])}</p>")
            elif b[0] == "img":
                data = base64.b64encode(b[1].read_bytes()).decode()
                body.append(f'<figure><img src="data:image/png;base64,{data}" '
                            f'alt="{html.escape(b[2])}"><figcaption>{html.escape(b[2])}'
                            "</figcaption></figure>")
            else:
                head = "".join(f"<th>{html.escape(h)}</th>" for h in b[1])
                rows = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>"
                               for r in b[2])
                body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        style = ("body{font-family:sans-serif;max-width:60rem;margin:2rem auto;line-height:1.45;"
                 "color:#222}img{max-width:100%}figure{margin:1rem 0}figcaption{font-size:.9em;"
                 "color:#555}table{border-collapse:collapse;margin:1rem 0;font-size:.9em}"
                 "td,th{border:1px solid #ccc;padding:.25rem .5rem;text-align:right}"
                 "th{background:#f3f3f3}code{background:#f3f3f3;padding:0 .2rem}")
        return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>"
                f"{html.escape(self.title)}</title><style>{style}</style></head><body>"
                + "\n".join(body) + "</body></html>")

    def write(self, out_dir: Path) -> tuple[Path, Path]:
        md = out_dir / "report.md"
        md.write_text(self.to_markdown(out_dir))
        page = out_dir / "report.html"
        page.write_text(self.to_html())
        return md, page


def _cell(c) -> str:
    if isinstance(c, float):
        return f"{c:.4g}"
    return str(c)


def _inline(text: str) -> str:
    """Escape, then render `code` spans and **bold** of the Markdown we write."""
    import re

    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)
