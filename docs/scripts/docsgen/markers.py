"""The generated spans of the pages: `<!-- gen:KEY -->TEXT<!-- /gen -->`.

A span whose TEXT starts on a new line is a block (a table, a list); the line breaks around
it are kept as they are."""

import re
from pathlib import Path

SPAN = re.compile(r"<!-- gen:([A-Za-z0-9_.\-]+) -->(.*?)<!-- /gen -->", re.S)
PAGES = ["README.md", "docs/*.md"]
# what may stand before a span at the start of a line without a word: indentation, list and
# quote markers
LEAD = re.compile(r"[ \t]*(?:(?:[*+-]|\d+[.)]|>)[ \t]+)*")


def pages(root):
    out = []
    for pattern in PAGES:
        out.extend(sorted(Path(root).glob(pattern)))
    return out


def _in_code(text, pos):
    """Whether `pos` lies in a fenced block or an inline code span (an example of the syntax)."""
    fences = sum(1 for line in text[:pos].splitlines() if line.lstrip().startswith("```"))
    line = text[text.rfind("\n", 0, pos) + 1 : pos]
    return fences % 2 == 1 or line.count("`") % 2 == 1


def spans(text):
    """The matches of SPAN in `text` that are spans, not examples in code."""
    return [m for m in SPAN.finditer(text) if not _in_code(text, m.start())]


def _strip(text):
    """(leading break, body, trailing break) of a span's text."""
    lead = "\n" if text.startswith("\n") else ""
    trail = "\n" if text.endswith("\n") and lead else ""
    return lead, text[len(lead) : len(text) - len(trail)], trail


def scan(root):
    """{key: (page, documented text)}; a key twice is an error."""
    found = {}
    for page in pages(root):
        text = page.read_text()
        for m in spans(text):
            key = m.group(1)
            block = m.group(2).startswith("\n")
            line_start = text.rfind("\n", 0, m.start()) + 1
            at_line_start = LEAD.fullmatch(text[line_start : m.start()]) is not None
            if at_line_start and not block:
                # a line that starts with "<!--" is an HTML block in Markdown: the text after
                # the comment would show raw and break its paragraph
                line = text.count("\n", 0, m.start()) + 1
                raise SystemExit(f"{page}:{line}: the inline span {key!r} starts a line; put a word before it")
            if key in found:
                raise SystemExit(f"{page}: key {key!r} is also in {found[key][0]}")
            found[key] = (page, _strip(m.group(2))[1])
    return found


def rewrite(root, texts):
    """Put `texts` ({key: plain text}) into the pages; returns the pages changed."""
    changed = []
    for page in pages(root):
        old = page.read_text()

        def put(m):
            key = m.group(1)
            if key not in texts or _in_code(old, m.start()):
                return m.group(0)
            lead, _, trail = _strip(m.group(2))
            return f"<!-- gen:{key} -->{lead}{texts[key]}{trail}<!-- /gen -->"

        new = SPAN.sub(put, old)
        if new != old:
            page.write_text(new)
            changed.append(page)
    return changed
