"""The report's "why" sections: each tests a hypothesis for where our results and the paper's part ways.

A section is a function ``(frame, figures) -> Section`` (its title, its answer in plain words and its body; None
where the figures it reads are not drawn); ``SECTIONS`` lists them in the report's order.
A new "why" is a module here and an entry in ``SECTIONS``.
"""

from . import catch_up, goal_view, learners, paper_vs_code, snake_loss, speed_unit
from .section import Section

SECTIONS = (goal_view.section, speed_unit.section, catch_up.section, learners.section, snake_loss.section,
            paper_vs_code.section)

__all__ = ["SECTIONS", "Section"]
