"""MkDocs hook: the site's home page is the README, with its links into docs/ made relative to
the site and its links to files outside docs/ kept as plain text (they are in the repository,
not in the site)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def on_page_markdown(markdown: str, page: Any, **_: Any) -> str:
    if page.file.src_uri != "index.md":
        return markdown
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    # a link to a repository file outside docs/ becomes its path, in code
    text = re.sub(r"\[([^\]]+)\]\((?!https?:|#|docs/)([^)]+)\)", r"\1 (`\2`)", text)
    return re.sub(r"\]\(docs/", "](", text)
