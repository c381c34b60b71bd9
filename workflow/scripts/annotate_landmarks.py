"""Place the 68 points automatically on the exported frames (issue 25 item 1); hand
annotations win where the corpus has them."""

import json
import shutil
from pathlib import Path

from talkinghead.annotate import env
from talkinghead.io import replace_folder, write_text_atomic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    env.require()
    params = snakemake.params
    summary = {}

    def build(tmp: Path) -> None:
        out = tmp / params.speaker
        record = tmp / "summary.json"
        env.run_detector(
            ["--listing", snakemake.input.listing, "--images", snakemake.input.images]
            + ["-o", str(out), "--face", str(params.face), "--min-iod", str(params.min_iod_px)]
            + ["--summary", str(record)],
            quiet=True,
        )
        summary.update(json.loads(record.read_text()))
        record.unlink()
        manual = Path(params.manual_folder) / params.speaker
        kept = 0
        if params.keep_manual and manual.is_dir():
            for path in sorted(manual.glob("*/*.pts")):
                target = out / path.parent.name / path.name
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(path, target)
                kept += 1
        summary["manual_kept"] = kept

    replace_folder(snakemake.output.annotations, build)
    write_text_atomic(snakemake.output.summary, json.dumps(summary, indent=1) + "\n")
    log.info(
        "%d frames annotated automatically, %d without a usable face, %d hand annotations kept",
        summary["images"],
        summary["skipped"],
        summary["manual_kept"],
    )
    for line in summary["skipped_frames"][:20]:
        log.info("  skipped: %s", line)
