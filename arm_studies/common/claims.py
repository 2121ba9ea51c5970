"""Claims as data, and their verdicts: the text's reading first, then the sensitivity count.

A :class:`Claim` is fixed before the runs: its statement, the OCR line it rests on, the
predicate that turns measured numbers into a verdict word, and the names of the ledger
readings that hold its thresholds (so the thresholds are data, declared with their source).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from .ledger import Ledger
from .tables import markdown_table


@dataclass(frozen=True)
class Claim:
    """``predicate(measured, thresholds)`` returns one of ``verdicts``; ``thresholds`` names ledger readings;
    ``positive``: the verdict word that counts as the claim holding (for the sensitivity count)."""

    id: str
    statement: str
    ocr: str
    predicate: Callable[[Mapping, Mapping], str]
    thresholds: tuple[str, ...] = ()
    verdicts: tuple[str, ...] = ("confirmed", "partly", "not confirmed")

    @property
    def positive(self) -> str:
        return self.verdicts[0]

    def threshold_values(self, ledger: Ledger) -> dict:
        return {name: ledger.value(name) for name in self.thresholds}

    def judge(self, measured: Mapping, ledger: Ledger) -> str:
        """The verdict on ``measured`` under ``ledger``'s thresholds; a word outside ``verdicts`` is a defect."""
        word = self.predicate(measured, self.threshold_values(ledger))
        if word not in self.verdicts:
            raise ValueError(f"claim {self.id}: the predicate returned {word!r}, not one of {self.verdicts}")
        return word


def sensitivity_count(verdicts: Mapping[str, str], positive: str) -> str:
    """``"<positive> under k of n readings"`` over ``verdicts`` (reading label -> verdict word)."""
    k = sum(v == positive for v in verdicts.values())
    return f"{positive} under {k} of {len(verdicts)} readings"


def verdict_cell(claim: Claim, text_verdict: str, alternatives: Mapping[str, str] | None = None,
                 reading: str = "the text's reading") -> str:
    """A verdict row's cell: the text-reading verdict with its OCR line, and the sensitivity count
    (``alternatives``: every reading's verdict, the text's reading among them) where there are any.
    ``reading``: what the first verdict is under, where the text leaves a choice open."""
    cell = f'**{text_verdict}** under {reading} (OCR: "{claim.ocr}")'
    if alternatives:
        cell += f"; {sensitivity_count(alternatives, claim.positive)}"
    return cell


def sensitivity_table(verdicts: Mapping[str, str], numbers: Mapping[str, str] | None = None) -> str:
    """The table behind a sensitivity count: one row per reading, its verdict and (optionally) its numbers."""
    header = ["reading", "verdict"] + (["numbers"] if numbers is not None else [])
    rows = [[label, word] + ([numbers.get(label, "-")] if numbers is not None else [])
            for label, word in verdicts.items()]
    return markdown_table(header, rows)


def unknown_thresholds(claims, ledger: Ledger) -> list[str]:
    """``claim: name`` for every threshold a claim names that the ledger does not declare."""
    return [f"{c.id}: {n}" for c in claims for n in c.thresholds if n not in ledger]
