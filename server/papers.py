"""The five seed papers the lessons reproduce: who wrote them, what they are called, where
and when they appeared. The catalogue names each paper over its lessons (a lesson's
``paper:`` key is the id here).

Facts come from the seed texts (``../shared/seeds/``, beside the repository) unless a
paper's ``note`` says otherwise; what neither the seed nor the reference list of
docs/models/README.md gives is left empty rather than guessed (paper 003's authors and
year).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Paper:
    """One seed paper. ``authors`` are full names as printed, in the paper's order;
    empty when our copy does not give them. ``year`` is None when unknown."""

    id: str
    authors: tuple[str, ...]
    title: str
    venue: str = ""
    year: int | None = None
    note: str = ""  # where a fact not taken from the seed text comes from, or what is missing

    @property
    def short_authors(self) -> str:
        """Family names as a citation gives them: "Li, Liu & Yan" ("" when unknown)."""
        names = [a.split()[-1] for a in self.authors]
        if len(names) <= 1:
            return "".join(names)
        return f"{', '.join(names[:-1])} & {names[-1]}"

    def to_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "authors": list(self.authors),
            "short_authors": self.short_authors,
            "title": self.title,
            "venue": self.venue,
            "year": self.year,
            "note": self.note,
        }


PAPERS: dict[str, Paper] = {
    p.id: p
    for p in (
        Paper(
            "000",
            ("Rastko R. Šelmić", "Frank L. Lewis"),
            "Neural network approximation of piecewise continuous functions: application "
            "to friction compensation",
            "Soft Computing and Intelligent Systems: Theory and Applications, ch. 20 "
            "(N. K. Sinha and M. M. Gupta, eds.), Academic Press",
            2000,
        ),
        Paper(
            "001",
            ("F. G. Rossomando", "C. Soria", "R. Carelli"),
            "Adaptive neural sliding mode compensator for a class of nonlinear systems "
            "with unmodeled uncertainties",
            "Engineering Applications of Artificial Intelligence 26, 2251–2259",
            2013,
            note="our copy of the paper starts at the abstract: the title is the published "
            "one (as docs/models/README.md cites it); authors, journal and year are from "
            "the page headers",
        ),
        Paper(
            "002",
            ("L. B. Gutiérrez", "F. L. Lewis", "J. Andy Lowe"),
            "Implementation of a neural network tracking controller for a single flexible "
            "link: comparison with PD and PID controllers",
            "IEEE Transactions on Industrial Electronics 45(2)",
            1998,
            note="journal and year from docs/models/README.md (not in our copy of the paper)",
        ),
        Paper(
            "003",
            (),
            "Applied soft computing robot motion control",
            "Automatika",
            None,
            note="authors and year are not in our copy of the paper; the journal is from "
            "docs/models/README.md",
        ),
        Paper(
            "004",
            ("Yangmin Li", "Yugang Liu", "Shaoze Yan"),
            "Adaptive neural-network control for redundant nonholonomic mobile modular "
            "manipulators",
            "ISNN 2005 (J. Wang, X. Liao and Z. Yi, eds.), LNCS 3498, pp. 271–276, Springer",
            2005,
        ),
    )
}


def paper(paper_id: str) -> Paper:
    """The paper ``paper_id``; an id we do not know gets an entry with its id only, so a
    lesson naming a new paper is still grouped under it."""
    return PAPERS.get(paper_id) or Paper(paper_id, (), "")
