"""The little Markdown the leaderboard writes, rendered to HTML (escaped): headings (``#``),
paragraphs, ``- `` lists, pipe tables, and inline ```code``` → ``<code>``, ``**b**`` →
``<b>``, ``[text](url)`` → ``<a>``. Nothing else is interpreted; every other character is
escaped, so the page shows the text and never a literal backtick of the Markdown."""

from __future__ import annotations

import html
import re

__all__ = ["inline_html", "markdown_html", "md_table"]

_TOKEN = re.compile(r"`([^`]+)`|\*\*(.+?)\*\*|\[([^\]]+)\]\(([^)\s]+)\)")


def inline_html(text: str) -> str:
    """One line of Markdown (code spans, bold, links) as escaped HTML."""
    out, pos = [], 0
    for m in _TOKEN.finditer(text):
        out.append(html.escape(text[pos:m.start()]))
        code, bold, label, url = m.groups()
        if code is not None:
            out.append(f"<code>{html.escape(code)}</code>")
        elif bold is not None:
            out.append(f"<b>{inline_html(bold)}</b>")
        else:
            out.append(f"<a href=\"{html.escape(url, quote=True)}\">{inline_html(label)}</a>")
        pos = m.end()
    out.append(html.escape(text[pos:]))
    return "".join(out)


def _cells(line: str) -> list[str]:
    body = line.strip()[1:-1] if line.strip().endswith("|") else line.strip()[1:]
    parts = re.split(r"(?<!\\)\|", body)
    return [p.strip().replace("\\|", "|") for p in parts]


def markdown_html(md: str) -> str:
    """A Markdown document of the forms above as HTML (block by block)."""
    out: list[str] = []
    lines = md.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        s = line.strip()
        if not s:
            i += 1
        elif s.startswith("#"):
            level = min(len(s) - len(s.lstrip("#")), 6)
            out.append(f"<h{level}>{inline_html(s[level:].strip())}</h{level}>")
            i += 1
        elif s.startswith("|"):
            block = []
            while i < len(lines) and lines[i].strip().startswith("|"):
                block.append(lines[i])
                i += 1
            head = _cells(block[0])
            rows = [_cells(r) for r in block[2:]] if len(block) > 1 else []
            th = "".join(f"<th>{inline_html(c)}</th>" for c in head)
            body = "".join("<tr>" + "".join(f"<td>{inline_html(c)}</td>" for c in r)
                           + "</tr>" for r in rows)
            out.append(f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>")
        elif s.startswith("- "):
            items = []
            while i < len(lines) and lines[i].strip().startswith("- "):
                items.append(f"<li>{inline_html(lines[i].strip()[2:])}</li>")
                i += 1
            out.append("<ul>" + "".join(items) + "</ul>")
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not lines[i].strip().startswith(
                    ("#", "|", "- ")):
                para.append(lines[i].strip())
                i += 1
            out.append(f"<p>{inline_html(' '.join(para))}</p>")
    return "\n".join(out)


def md_table(head: list[str], rows: list[list[str]]) -> str:
    """A Markdown pipe table: the header ``head`` and the ``rows`` (cells as text; a ``|``
    inside a cell is escaped)."""
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(lines)
