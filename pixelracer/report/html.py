"""A small builder of one self-contained HTML page: sections, tables, figures as data URIs, no scripts,
no external resources (it opens offline, from a file, in any browser)."""
from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

CSS = """
body{font-family:-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:0;color:#1d2126;background:#f6f7f9}
header{background:#1d2126;color:#f6f7f9;padding:18px 32px}
header h1{margin:0 0 4px 0;font-size:22px} header p{margin:0;color:#b7bec7;font-size:13px}
nav{padding:8px 32px;background:#e9ecf0;font-size:13px} nav a{margin-right:14px;color:#1d4f91;text-decoration:none}
main{padding:8px 32px 40px 32px;max-width:1180px}
section{background:#fff;border:1px solid #dde1e6;border-radius:6px;padding:14px 20px;margin:16px 0}
h2{font-size:18px;margin:4px 0 10px 0} h3{font-size:15px;margin:14px 0 6px 0}
table{border-collapse:collapse;font-size:13px;margin:6px 0}
th,td{border-bottom:1px solid #e3e6ea;padding:4px 10px;text-align:left;vertical-align:top}
th{background:#f0f2f5} td.num{text-align:right;font-variant-numeric:tabular-nums}
tr.mine td{background:#fff6d6;font-weight:600}
figure{margin:10px 0;display:inline-block;vertical-align:top;max-width:100%}
figure img{max-width:min(100%,800px);border:1px solid #e3e6ea} figcaption{font-size:12px;color:#5a636e;max-width:720px}
figure img.pixel{image-rendering:pixelated;width:576px;max-width:100%}
p.note{color:#5a636e;font-size:13px} code{background:#f0f2f5;padding:1px 4px;border-radius:3px}
details summary{cursor:pointer;color:#1d4f91;font-size:13px}
pre{font-size:12px;background:#f6f7f9;padding:8px;overflow-x:auto}
"""


def esc(value: Any) -> str:
    """Text for HTML (None as an empty cell)."""
    return "" if value is None else html.escape(str(value), quote=True)


def data_uri(data: bytes, mime: str) -> str:
    """bytes as a data: URI (figures inside the page)."""
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


MIME = {"png": "image/png", "gif": "image/gif", "jpg": "image/jpeg", "jpeg": "image/jpeg", "svg": "image/svg+xml"}


def figure(data: bytes, kind: str, caption: str = "", alt: str = "", css_class: str = "") -> str:
    """An <img> of the bytes (png, gif, jpg, svg), with a caption."""
    cls = f' class="{esc(css_class)}"' if css_class else ""
    cap = f"<figcaption>{esc(caption)}</figcaption>" if caption else ""
    return (f'<figure><img{cls} alt="{esc(alt or caption)}" src="{data_uri(data, MIME[kind])}">{cap}</figure>')


def table(header: Sequence[str] | None, rows: Iterable[Sequence[Any]], numeric: Iterable[int] = (),
          marked: Iterable[int] = ()) -> str:
    """A table (header None: none); `numeric` columns align right, rows whose index is in `marked`
    are highlighted; None shows as '-'."""
    numeric, marked = set(numeric), set(marked)
    head = "" if header is None else "<thead><tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr></thead>"
    body = []
    for i, row in enumerate(rows):
        cells = "".join(f'<td class="num">{esc(_cell(c))}</td>' if j in numeric else f"<td>{esc(_cell(c))}</td>"
                        for j, c in enumerate(row))
        body.append(f'<tr class="mine">{cells}</tr>' if i in marked else f"<tr>{cells}</tr>")
    return f"<table>{head}<tbody>{''.join(body)}</tbody></table>"


def _cell(value: Any) -> Any:
    return "-" if value is None else value


def key_values(pairs: Iterable[tuple[str, Any]]) -> str:
    """A two-column table of names and values (dicts and lists as compact JSON)."""
    rows = [(k, json.dumps(v, default=str) if isinstance(v, (dict, list, tuple)) else v) for k, v in pairs]
    return table(None, rows)


def para(text: str, note: bool = False) -> str:
    return f'<p class="note">{esc(text)}</p>' if note else f"<p>{esc(text)}</p>"


def details(summary: str, inner_html: str) -> str:
    return f"<details><summary>{esc(summary)}</summary>{inner_html}</details>"


def pre(text: str) -> str:
    return f"<pre>{esc(text)}</pre>"


@dataclass
class Page:
    """A page of sections; `render()` gives the whole HTML document."""

    title: str
    subtitle: str = ""
    sections: list[tuple[str, str, str]] = field(default_factory=list)

    def add(self, title: str, *blocks: str) -> None:
        """A section of HTML blocks (from the functions of this module)."""
        anchor = "s" + str(len(self.sections) + 1)
        self.sections.append((anchor, title, "".join(blocks)))

    def render(self) -> str:
        nav = "".join(f'<a href="#{a}">{esc(t)}</a>' for a, t, _ in self.sections)
        body = "".join(f'<section id="{a}"><h2>{esc(t)}</h2>{inner}</section>' for a, t, inner in self.sections)
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
                f"<title>{esc(self.title)}</title><style>{CSS}</style></head><body>"
                f"<header><h1>{esc(self.title)}</h1><p>{esc(self.subtitle)}</p></header>"
                f"<nav>{nav}</nav><main>{body}</main></body></html>\n")
