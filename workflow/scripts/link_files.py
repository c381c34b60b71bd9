"""Place files under new names by hard link (copy where links are impossible)."""

import os
import shutil

from talkinghead.runlog import rule_log

with rule_log(snakemake):
    for src, dst in zip(snakemake.input, snakemake.output, strict=True):
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        try:
            os.link(src, dst)
        except OSError:
            shutil.copyfile(src, dst)
