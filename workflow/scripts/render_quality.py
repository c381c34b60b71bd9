"""Whole-frame reconstruction of the test clips: fitted codes decoded by both renderers against
the real frames (PSNR, SSIM, the seam along the hull), and three frames side by side."""

import numpy as np
import pandas as pd

from talkinghead import aam
from talkinghead import experiment as ex
from talkinghead import frames as frame_store
from talkinghead import render_quality as rq
from talkinghead.runlog import rule_log

# the earlier renderer first, then the new one (the table's rows, the figure's columns)
LABELS = {"mask": "earlier: face on the mean background", "plate": "new: plate, feathered face"}

with rule_log(snakemake) as log:
    model = aam.load_model(snakemake.input.model)
    scores = {name: [] for name in LABELS}
    shown = {"real frame": [], **{LABELS[name]: [] for name in LABELS}}
    titles = []
    for code_path, frame_path in zip(snakemake.input.codes, snakemake.input.frames, strict=True):
        clip = ex.clip_of(code_path)
        with np.load(code_path) as fit:
            ok = np.array([not s.startswith("failed") for s in fit["status"]])
            codes, poses = fit["codes"][ok], fit["poses"][ok]
        if not ok.any():
            log.warning("%s: every fit failed; left out", clip)
            continue
        real = frame_store.load_images(frame_path, np.flatnonzero(ok))  # decoded from the video
        shapes = aam.decode_landmarks(model, codes, placement=poses)
        # the figure: three frames spread over the first clip
        pick = (
            sorted(set(np.linspace(0, len(codes) - 1, 3).round().astype(int))) if not titles else []
        )
        for name in LABELS:
            decoded = aam.decode(model, codes, placement=poses, renderer=name)
            table = pd.DataFrame(rq.clip_scores(real, decoded, shapes))
            scores[name].append(table.assign(clip=clip))
            shown[LABELS[name]] += [decoded[i] for i in pick]
        shown["real frame"] += [real[i] for i in pick]
        titles += [f"clip {clip}, frame {i}" for i in pick]
        log.info("%s: %d frames compared (%d failed fits left out)", clip, ok.sum(), (~ok).sum())
    rows = []
    for name in LABELS:
        table = pd.concat(scores[name])
        means = table.drop(columns="clip").mean()
        rows.append(
            {
                "renderer": name,
                "frames": len(table),
                **means.round(4).to_dict(),
                "seam_ratio": round(means["seam"] / means["seam_real"], 4),
            }
        )
    summary = pd.DataFrame(rows)
    summary.to_csv(snakemake.output.table, sep="\t", index=False)
    fig = rq.plot_comparison(shown, titles)
    fig.savefig(snakemake.output.figure, dpi=110)
    log.info("\n%s", summary.to_string(index=False))
