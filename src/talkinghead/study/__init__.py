"""The user study of paper 4.4: blinded stimuli, a static questionnaire page, analysis.

The paper asked 62 people four questions about talking heads (TH) made by the
proposed method (acoustic features -> BBF) and the comparative one (phonemes +
emotion label -> BBF):

(i)   "Watch a TH without voice (i.e. video only), then answer which emotion does
      the TH express" -- one of the 7 SAVEE emotions (Fig. 6);
(ii)  "Watch two THs with voice, then answer which TH is more correctly reproducing
      the vocal expression" -- 77 % chose the proposed method;
(iii) "the degree of compatibility between video and voice" on a five-point scale,
      for each TH of the pair (Fig. 7);
(iv)  "the naturalness" on a five-point scale, for each TH of the pair (Fig. 8).

Workflow
--------
1. :func:`make_study_design` pairs and blinds the stimuli and returns ``(design,
   key)``. :func:`write_study` writes the study folder respondents get (``index.html``,
   ``design.json``, ``videos/``) and the key *outside* that folder.
2. Respondents open ``index.html`` (from disk or any static web server), enter the
   respondent id they were given, answer, and save a JSON answer file.
3. :func:`load_answers` reads a folder of answer files, rejecting malformed,
   incomplete and duplicated ones by name; :func:`analyse` computes the paper's
   results; :func:`plot_fig6`, :func:`plot_fig7`, :func:`plot_fig8` draw the figures.

Modules, each importing only those above it
-------------------------------------------
- :mod:`~talkinghead.study.design`: the design and key (formats), the presentation order
  and its PRNG (mirrored in the page's JavaScript);
- :mod:`~talkinghead.study.page`: the page, the study folder, the browser screenshot;
- :mod:`~talkinghead.study.answers`: the answer-file format and reading a folder of them;
- :mod:`~talkinghead.study.statistics`: the paper's results from the answers;
- :mod:`~talkinghead.study.figures`: Figs. 6-8.

Everything public is also importable from the package itself (``from talkinghead import
study; study.make_study_design(...)``).
"""

from talkinghead.study.answers import (
    ANSWER_COLUMNS,
    ANSWERS_FORMAT,
    ANSWERS_VERSION,
    REGIONS,
    load_answers,
)
from talkinghead.study.design import (
    DESIGN_FORMAT,
    DESIGN_VERSION,
    KEY_FORMAT,
    KEY_VERSION,
    PART_OF_QUESTION,
    QUESTIONS,
    RATING_QUESTIONS,
    SCALE_ANCHORS,
    SCALE_POINTS,
    check_design,
    make_study_design,
    presentation_order,
    required_videos,
)
from talkinghead.study.figures import (
    plot_fig6,
    plot_fig7,
    plot_fig8,
    plot_rating_distribution,
)
from talkinghead.study.page import (
    BROWSER_ARGS,
    render_questionnaire,
    screenshot_page,
    write_study,
)
from talkinghead.study.statistics import PAPER_PREFERENCE, analyse

__all__ = [
    "ANSWERS_FORMAT",
    "ANSWERS_VERSION",
    "ANSWER_COLUMNS",
    "BROWSER_ARGS",
    "DESIGN_FORMAT",
    "DESIGN_VERSION",
    "KEY_FORMAT",
    "KEY_VERSION",
    "PAPER_PREFERENCE",
    "PART_OF_QUESTION",
    "QUESTIONS",
    "RATING_QUESTIONS",
    "REGIONS",
    "SCALE_ANCHORS",
    "SCALE_POINTS",
    "analyse",
    "check_design",
    "load_answers",
    "make_study_design",
    "plot_fig6",
    "plot_fig7",
    "plot_fig8",
    "plot_rating_distribution",
    "presentation_order",
    "render_questionnaire",
    "required_videos",
    "screenshot_page",
    "write_study",
]
