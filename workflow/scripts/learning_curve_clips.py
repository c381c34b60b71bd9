"""One job's new clips of the learning curve, as one folder (all or nothing): each clip's wav,
labels and ground truth written without video (talkinghead.simulated.generate_clip_truth), then
its acoustic and phoneme inputs and its codes from the true landmarks
(talkinghead.learning_curve.clip_inputs)."""

import numpy as np

from talkinghead import aam, phonetic, simulated
from talkinghead.audio import load_audio
from talkinghead.io import replace_folder, write_npz
from talkinghead.learning_curve import clip_inputs, extra_name
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p, syn = snakemake.params, snakemake.params.synthetic
    model = aam.load_model(snakemake.input.model)
    phones = phonetic.read_phone_set(snakemake.input.phones)
    edge = p.edge_phone if p.edge_phone in phones else None
    batch = int(snakemake.wildcards.part[1:].split("g")[0])

    def encode(shapes):
        return aam.shape_code_from_landmarks(model, shapes)

    def build(out):
        for plan in p.plans:
            summary = simulated.generate_clip_truth(
                out / "corpus", plan, fps=syn["fps"], size=(syn["width"], syn["height"]),
                sr=syn["sample_rate"],
            )  # fmt: skip
            files = simulated.clip_paths(out / "corpus", plan)
            audio, sr = load_audio(files["audio"])
            with np.load(files["ground_truth"]) as truth:
                labels = phonetic.read_labels(files["labels"])
                made = clip_inputs(audio, sr, dict(truth), labels, phones, plan.emotion_code,
                                   encode, p.acoustic, p.window_s, edge)  # fmt: skip
            name = extra_name(batch, plan.clip_id)
            for kind in ("acoustic", "phonetic"):
                (out / kind).mkdir(exist_ok=True)
                np.save(out / kind / f"{name}.npy", made[kind])
            write_npz(out / "codes" / f"{name}.npz", {"codes": made["codes"]})
            log.info("%s (%s, seed %d): %s", name, plan.emotion, plan.seed, summary)

    replace_folder(snakemake.output[0], build)
