"""Automatic 68-point iBUG landmarks (issue 25 item 1).

- :mod:`talkinghead.annotate.mapping` -- the fixed face-mesh-to-68 index table (numpy only)
- :mod:`talkinghead.annotate.env`     -- finding the optional environment (``.venv-annotate``)
- :mod:`talkinghead.annotate.mesh`    -- the detector; runs only in ``.venv-annotate``
- :mod:`talkinghead.annotate.command` -- ``talkinghead annotate`` (main environment)

Nothing here is imported by the main package at top level.
"""
