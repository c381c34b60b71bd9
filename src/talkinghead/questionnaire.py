"""The old name of :mod:`talkinghead.study` (the user study of paper 4.4), kept for imports.

New code imports :mod:`talkinghead.study` (or its modules ``design``, ``page``, ``answers``,
``statistics``, ``figures``); the names here are the same objects.
"""

from talkinghead.study import *  # noqa: F403
from talkinghead.study import __all__ as _study_all
from talkinghead.study.design import DESIGN_VERSION as FORMAT_VERSION

__all__ = [*_study_all, "FORMAT_VERSION"]
