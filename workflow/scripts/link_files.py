"""Place files (or folders) from a staging tree under their final names by hard link."""

import os
import shutil
from pathlib import Path

from talkinghead.runlog import rule_log


def link(src: Path, dst: Path) -> None:
    if not src.exists() and src.parts[-3] == "Landmarks":
        dst.mkdir(parents=True, exist_ok=True)  # a clip with no annotations (not training)
        return
    if src.is_dir():
        dst.mkdir(parents=True, exist_ok=True)
        for child in sorted(src.iterdir()):
            link(child, dst / child.name)
        return
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copyfile(src, dst)


with rule_log(snakemake):
    stage = Path(snakemake.input[0])
    for rel, dst in zip(snakemake.params.sources, snakemake.output, strict=True):
        link(stage / rel, Path(dst))
