"""What a "why" section gives the report: its title, its answer in plain words, and its body."""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Section:
    title: str  # the report's heading, without "## "
    finding: str  # the answer in plain words, its headline in bold first ("**No.** ...")
    lines: tuple[str, ...]  # the body, markdown lines (the finding among them)
    # the question the finding's headline answers, as README's summary asks it; "" where the title asks it
    question: str = ""

    @property
    def headline(self) -> str:
        """The finding's bold headline, without the stars ("No."), for a one-line summary."""
        match = re.match(r"\*\*(.+?)\*\*", self.finding)
        return match.group(1) if match else self.finding

    @property
    def anchor(self) -> str:
        """The heading's anchor as GitHub renders it (lower case, punctuation dropped, spaces to hyphens)."""
        return re.sub(r"[^\w\- ]", "", self.title.lower()).replace(" ", "-")

    def markdown(self) -> list[str]:
        return [f"## {self.title}", "", *self.lines]
