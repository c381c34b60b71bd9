"""Cross-field checks of the workflow configuration, run at start next to the schema's.

The JSON schema (``config/schema.yaml``) checks each value on its own; :func:`check_config`
checks what only several values together decide and what a later rule would otherwise find
out after minutes of work: F0 limits in order and below the Nyquist rate, one Lucas-Kanade
iteration count per AAM scale, enough annotated training frames for the AAM's components, at
least two training clips, and a CUDA device where ``train.device`` asks for one. Each problem
is one :class:`~talkinghead.errors.InputError` naming the config key.

:func:`check_removed_keys` names a key of an older configuration that is no longer read
(:data:`REMOVED_KEYS`) and the key or rule that replaced it; the schema lets such keys through
(``$defs/removed``) so that this one line, not a schema error, is what the user sees.

:func:`check_videos_config` names a key that a corpus of one's own videos cannot honour.
"""

from __future__ import annotations

import os
from pathlib import Path

from talkinghead.errors import InputError

#: Keys an older configuration may still hold, ``(section, key)``, and what replaced each.
REMOVED_KEYS = {
    ("acoustic", "variant"): (
        "the network input decides the feature set: input acoustic has the paper's features, "
        "input robust the recording-path-robust ones (talkinghead.networks.INPUTS); the "
        "exported model's is synthesize.input"
    ),
    ("synthesize", "features"): (
        "use synthesize.input: robust (was features: robust) or acoustic (was features: paper)"
    ),
    ("coupling_sweep", "rho"): "use coupling_sweep.coupling (the same list of couplings)",
}

#: SWIPE'/RAPT analyse audio at no more than this rate, Hz (:data:`talkinghead.pitch.F0_MAX_SR`).
F0_ANALYSIS_RATE = 16000


def check_config(config: dict, train_clips: list[str] | None = None) -> None:
    """Raise :class:`InputError` naming the key of the first cross-field problem of a
    (schema-validated) workflow ``config``; ``train_clips``: the training clips of the split."""
    check_removed_keys(config)
    check_corpus_name(config["corpus"]["name"])
    _check_f0(config)
    _check_aam(config, train_clips)
    if train_clips is not None and len(train_clips) < 2:
        split = config["split"]
        raise InputError(
            f"split: n_val {split['n_val']} + n_test {split['n_test']} leave "
            f"{len(train_clips)} training clip(s); training needs at least 2"
        )
    device = config["train"].get("device", "cpu")
    if device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise InputError(
                "train.device: 'cuda' but torch sees no CUDA device on this machine "
                "(use 'cpu', or 'auto' to take a GPU when there is one)"
            )


def check_removed_keys(config: dict) -> None:
    """Raise :class:`InputError` naming the first key of :data:`REMOVED_KEYS` that ``config``
    still holds, and what replaced it."""
    for (section, key), instead in REMOVED_KEYS.items():
        if key in (config.get(section) or {}):
            raise InputError(f"{section}.{key} is no longer a config key: {instead}")


def check_videos_config(config: dict, given: dict) -> None:
    """``corpus.kind: videos``: raise :class:`InputError` naming a key that such a corpus
    cannot honour. ``given`` is what the user's config files and ``--config`` set (not the
    project's ``config/config.yaml``, whose defaults say ``manual``): an explicit
    ``landmarks.source: manual`` (a video folder has no hand annotations; the AAM's frames
    are annotated by the face mesh), or ``corpus.transcripts`` (the transcripts of a video
    corpus are the ``corpus.labels`` CSV's ``transcript`` column)."""
    if config["corpus"]["kind"] != "videos":
        return
    if (given.get("landmarks") or {}).get("source") == "manual":
        raise InputError(
            "landmarks.source: manual, but corpus.kind videos has no hand annotations: set "
            "landmarks.source: automatic or leave it out (the face mesh annotates the AAM's "
            "frames)"
        )
    if config["corpus"].get("transcripts"):
        raise InputError(
            f"corpus.transcripts {config['corpus']['transcripts']!r} is not read for "
            "corpus.kind videos: give the transcripts in the corpus.labels CSV's transcript "
            'column, and set corpus.transcripts: ""'
        )


def check_corpus_name(name: str) -> None:
    """Outputs go to ``results/<name>/``: a name that is a path step (``.``, ``..``) or holds a
    separator would put them elsewhere."""
    if name in (".", "..") or set(name) & {"/", "\\"} or not name.strip():
        raise InputError(
            f"corpus.name {name!r}: names the folder results/<name>/, so it must be a plain "
            "folder name (not '.', '..' or a path)"
        )


def _check_f0(config: dict) -> None:
    f0 = config["acoustic"]
    f0_min, f0_max = float(f0.get("f0_min", 60.0)), float(f0.get("f0_max", 400.0))
    if f0_min >= f0_max:
        raise InputError(
            f"acoustic.f0_min ({f0_min:g} Hz) must be below acoustic.f0_max ({f0_max:g} Hz)"
        )
    rate = F0_ANALYSIS_RATE
    if config["corpus"]["kind"] == "synthetic":
        rate = min(rate, int(config["media"]["sample_rate"]))
    if f0_max >= rate / 2:
        raise InputError(
            f"acoustic.f0_max ({f0_max:g} Hz) must be below the Nyquist rate of the F0 "
            f"analysis ({rate / 2:g} Hz)"
        )


def _check_aam(config: dict, train_clips: list[str] | None) -> None:
    aam = config["aam"]
    scales = [float(s) for s in aam.get("scales", [0.5, 1.0])]
    iters = aam.get("max_iters", [20, 12])
    if len(iters) != len(scales):
        raise InputError(
            f"aam.max_iters: {len(iters)} iteration counts for {len(scales)} aam.scales "
            "(one per scale)"
        )
    if scales != sorted(scales) or scales[-1] != 1.0 or len(set(scales)) != len(scales):
        raise InputError(f"aam.scales {scales}: must be ascending, distinct, ending with 1.0")
    need = max(int(aam.get("n_shape", 8)), int(aam.get("n_appearance", 8))) + 2
    if int(aam.get("max_training_frames", 2000)) < need:
        raise InputError(
            f"aam.max_training_frames ({aam['max_training_frames']}) must be at least {need} "
            "for the components asked for (aam.n_shape / aam.n_appearance + 2)"
        )
    if train_clips is None:
        return
    if config["corpus"]["kind"] == "synthetic":
        per_clip = int(config["synthetic"]["annotated_frames_per_clip"])
        have, where = per_clip * len(train_clips), "synthetic.annotated_frames_per_clip"
    elif config.get("landmarks", {}).get("source", "manual") == "automatic":
        # the frames annotate_landmarks places the points on (hand annotations only replace some)
        have, where = int(aam.get("export_frames", 5400)), "aam.export_frames"
    else:
        folder = Path(config["corpus"]["root"]) / "Landmarks" / config["corpus"]["speaker"]
        if not folder.is_dir():
            return  # the annotation rule names the missing folder
        have = sum(
            len([f for f in os.listdir(folder / c) if f.endswith(".pts")])
            for c in train_clips
            if (folder / c).is_dir()
        )
        where = f"the annotations in {folder}"
    if have < need:
        raise InputError(
            f"{where}: {have} annotated training frames, but the AAM's "
            f"{aam.get('n_shape', 8)} shape / {aam.get('n_appearance', 8)} appearance "
            f"components need at least {need}"
        )
