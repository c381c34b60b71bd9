"""Speech-driven talking heads with expression and intonation.

A reference reproduction of "Generation of talking heads with facial expression
and intonation from speech" (BLSTM regression from low-level acoustic features
to AAM facial codes, trained on SAVEE speaker DC). Modules follow the paper:

- :mod:`talkinghead.savee`      -- SAVEE layout, clip ids, manifest, split (2.1, 4.1.1)
- :mod:`talkinghead.simulated`  -- the generated default corpus in SAVEE's layout
- :mod:`talkinghead.frames`     -- paired audio/image frames at the video rate (2.1)
- :mod:`talkinghead.audio`, :mod:`talkinghead.video` -- reading and writing media
- :mod:`talkinghead.landmarks`  -- iBUG ``.pts`` annotations (3.2)
- :mod:`talkinghead.aam`        -- the active appearance model, facial codes (3.2)
- :mod:`talkinghead.acoustic`   -- MFCC, energy, deltas, F0 (3.1)
- :mod:`talkinghead.phonetic`   -- triphone + position + emotion input (4.1.2)
- :mod:`talkinghead.models`, :mod:`talkinghead.training` -- FBF/BFF/BBF (2.2, 4.2)
- :mod:`talkinghead.metrics`, :mod:`talkinghead.evaluation` -- CORR, Table 1 (4.3)
- :mod:`talkinghead.study`      -- the user study (4.4)
- :mod:`talkinghead.synthesize`, :mod:`talkinghead.streaming` -- the synthesis part on
  anyone's speech, offline and live (2, Fig. 1)
"""

__version__ = "0.1.0"
