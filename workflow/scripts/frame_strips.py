"""The paper's Figs. 4 and 5: every 20th and every 5th frame; original, proposed, phoneme-based."""

import numpy as np

from talkinghead import aam, dataset, figures
from talkinghead.frames import load_images
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    model = aam.load_model(snakemake.input.model)
    path = snakemake.input.frames[0]
    clip = dataset.clip_of(path)
    original = load_images(path)
    rows = {"original": original}
    for label, name in (("proposed (BBF)", "proposed"), ("phoneme-based (BBF)", "phoneme")):
        with np.load(snakemake.input[name]) as data:
            rows[label] = aam.decode(model, data[clip])
    for out, step in ((snakemake.output.fig4, 20), (snakemake.output.fig5, 5)):
        title = f"test clip {clip}: every {step}th frame"
        figures.plot_frame_strip(rows, step=step, title=title).savefig(out, dpi=110)
    log.info("strips of clip %s", clip)
