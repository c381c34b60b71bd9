"""The oracle budget of a synthetic corpus: what drives the facial codes, and the best CORR
any predictor could reach from given information (issue 13).

Everything comes from the generator's ground truth (``GroundTruth/<spk>/<clip>.npz``),
whose stored drivers rebuild the stored landmarks
(:func:`talkinghead.simulated.rebuild_landmarks`). Codes are formed from landmarks by an
``encode`` function ``(F, 68, 2) -> (F, D)``; the workflow uses the AAM's shape model
(:func:`talkinghead.aam.shape_code_from_landmarks`: pose removed by a similarity
transform, projected on the shape modes, whitened), so the budget describes the shape
half of the codes the networks learn.

Variance shares (:func:`variance_shares`): for each driver, the landmarks are rebuilt
with that driver alone switched off; its share is the variance (summed over code
dimensions, over every frame of every clip) of the codes' change, over the variance of
the true codes. Drivers (:data:`DRIVERS`): ``phones`` (the visemes), ``label`` (the
emotion's expression, posture and articulation), ``voice_affect`` (the part
``rho * shared`` of the face's affect and the loudness gain of jaw and lips: what the
voice carries of the affect), ``head_brow`` (all head motion beyond the posture, and the
brow raises), ``unheard_affect`` (``sqrt(1 - rho**2) * independent``), ``blinks``. Drivers
interact (a head turn moves an expression), so the shares need not add up to 1.

Oracles (:data:`ORACLES`), each a prediction of every clip's codes:

- ``label_only``: the mean training code of the clip's emotion
  (:func:`talkinghead.evaluation.label_only_codes`);
- ``phones_label``: the face rebuilt from the true phones and label with every other
  driver at its mean (affect 0, loudness gain 1, head at the emotion's posture, no
  brow raise, no blink);
- ``phones_only``: the ``phones_label`` codes averaged over the emotions, weighted by
  their share of the training clips (the label unknown);
- ``voice_all``: ``phones_label`` plus everything the voice carries: the face's affect
  as far as the voice predicts it (``rho * shared``), the loudness gain, the head
  motion the F0 and energy predict (and the nods on accents), the expected brow raise
  on each F0 rise. Unpredictable parts stay at their means.

With every prosody coupling off (``Couplings.off()``) the voice predicts nothing more
of the face, and ``voice_all`` equals ``phones_label``.

The driver-by-driver account (:func:`driver_account`, issue 27) asks where a predictor
loses what the voice carries. The drivers (:data:`ACCOUNT_DRIVERS`: :data:`DRIVERS` with
``head_brow`` split into the head motion the voice predicts, ``voice_head``, and the rest,
``head_brow_events``) are switched on one after another, so that their parts of the codes add
up to the codes (:func:`driver_contributions`; switching one off at a time, as the budget
does, counts an interaction twice: the loudness gain scales the visemes). The predicted codes
are regressed on all the parts at once, per code dimension; a driver's recovered share is the
regression's gain on it, weighted by the driver's variance per dimension
(:func:`recovered_shares`): 1 when the prediction moves fully with that driver, 0 when it
ignores it; the true codes recover 1 of each.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

import numpy as np
import pandas as pd

from talkinghead.errors import InputError
from talkinghead.evaluation import label_only_codes
from talkinghead.frames import frame_times
from talkinghead.metrics import corr_frame, corr_time
from talkinghead.savee import EMOTIONS, parse_clip_id
from talkinghead.simulated import face as face_mod
from talkinghead.simulated import motion as motion_mod
from talkinghead.simulated.prosody import EMOTION_RULES
from talkinghead.simulated.truth import rebuild_landmarks, truth_tracks

DRIVERS = ("phones", "label", "voice_affect", "head_brow", "unheard_affect", "blinks")
ACCOUNT_DRIVERS = (
    "phones", "label", "voice_affect", "voice_head", "head_brow_events", "unheard_affect", "blinks",
)  # fmt: skip
ORACLES = ("label_only", "phones_only", "phones_label", "voice_all")
_REST = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])  # head pose at rest

Encoder = Callable[[np.ndarray], np.ndarray]


def _arr(truth: Mapping, key: str) -> np.ndarray:
    if key not in truth:
        raise InputError(f"ground truth lacks {key!r} (made by an older generator?)")
    return np.asarray(truth[key], dtype=float)


def without(truth: Mapping, driver: str) -> motion_mod.FaceTracks:
    """The clip's stored drivers with one of :data:`DRIVERS` switched off."""
    t = truth_tracks(truth)
    n = len(t.affect)
    if driver == "phones":
        return replace(t, phone_visemes=np.zeros_like(t.phone_visemes))
    if driver == "label":
        head = t.head - _arr(truth, "head_label") + _REST
        return replace(t, envelope=np.zeros(n), head=head, articulation=1.0)
    if driver == "voice_affect":
        return replace(t, affect=_arr(truth, "affect_unheard"), loudness_gain=np.ones(n))
    if driver == "head_brow":
        return replace(t, head=_arr(truth, "head_label"), brow=np.zeros(n))
    if driver == "unheard_affect":
        return replace(t, affect=_arr(truth, "affect_voice"))
    if driver == "blinks":
        return replace(t, blink=np.zeros(n))
    raise InputError(f"driver {driver!r}: use one of {', '.join(DRIVERS)}")


def _basis(truth: Mapping) -> face_mod.FaceBasis:
    return face_mod.face_basis(_arr(truth, "neutral_shape"))


def label_tracks(truth: Mapping, emotion: str) -> motion_mod.FaceTracks:
    """The face a predictor knowing the phones and the label ``emotion`` expects: every
    other driver at its mean (affect 0, loudness gain 1, posture only, no brow or blink)."""
    t = truth_tracks(truth)
    n = len(t.affect)
    times = frame_times(n, float(truth["fps"]))
    speech = tuple(float(v) for v in _arr(truth, "speech_span"))
    envelope = motion_mod.expression_envelope(times, speech, emotion)
    head = motion_mod.posture_head(emotion, envelope, _basis(truth).u)
    zero = np.zeros(n)
    return motion_mod.FaceTracks(
        t.phone_visemes, float(EMOTION_RULES[emotion].articulation), np.ones(n), zero,
        envelope, zero, zero, head,
    )  # fmt: skip


def voice_tracks(truth: Mapping) -> motion_mod.FaceTracks:
    """The face a predictor expects from the phones, the label and everything the voice
    carries (see the module's docstring)."""
    base = label_tracks(truth, str(truth["emotion"]))
    return replace(
        base,
        affect=_arr(truth, "affect_voice"),
        loudness_gain=_arr(truth, "loudness_gain"),
        brow=_arr(truth, "brow_voice"),
        head=_arr(truth, "head_voice"),
    )


def _landmarks(truth: Mapping, tracks: motion_mod.FaceTracks, emotion: str | None = None):
    field = None
    if emotion is not None:
        field = face_mod.expression_field(_basis(truth), emotion)
    return rebuild_landmarks(truth, tracks, field)


def true_codes(truths: Mapping[str, Mapping], encode: Encoder) -> dict[str, np.ndarray]:
    """Codes ``(F, D)`` of every clip's stored landmarks."""
    return {c: np.asarray(encode(np.asarray(t["landmarks"], float))) for c, t in truths.items()}


def variance_shares(
    truths: Mapping[str, Mapping], encode: Encoder, codes: Mapping[str, np.ndarray]
) -> pd.DataFrame:
    """Rows ``driver, share``: each driver's share of the code variance (over all clips'
    frames, summed over dimensions), one driver switched off at a time (the change is
    taken between two rebuilds, free of the stored landmarks' float32 rounding); a last
    row ``sum`` adds them up."""
    clips = list(truths)
    full = np.concatenate([codes[c] for c in clips])
    total = float(full.var(axis=0).sum())
    if total <= 0:
        raise InputError("variance_shares: the true codes do not vary")
    rebuilt = {c: encode(rebuild_landmarks(truths[c])) for c in clips}  # float32 rounding off
    rows = []
    for driver in DRIVERS:
        diff = [rebuilt[c] - encode(_landmarks(truths[c], without(truths[c], driver)))
                for c in clips]  # fmt: skip
        rows.append((driver, float(np.concatenate(diff).var(axis=0).sum()) / total))
    rows.append(("sum", sum(r[1] for r in rows)))
    return pd.DataFrame(rows, columns=["driver", "share"])


def oracle_codes(
    truths: Mapping[str, Mapping],
    encode: Encoder,
    codes: Mapping[str, np.ndarray],
    train_clips: Sequence[str],
) -> dict[str, dict[str, np.ndarray]]:
    """``{oracle: {clip: (F, D) predicted codes}}`` for :data:`ORACLES` over every clip."""
    emotions = [EMOTIONS[parse_clip_id(c).emotion] for c in train_clips]
    weights = {e: emotions.count(e) / len(emotions) for e in dict.fromkeys(emotions)}
    out: dict[str, dict[str, np.ndarray]] = {o: {} for o in ORACLES}
    out["label_only"] = label_only_codes(codes, train_clips, list(truths))
    for clip, truth in truths.items():
        own = str(truth["emotion"])
        per_emotion = {}
        for e in dict.fromkeys([own, *weights]):
            per_emotion[e] = encode(_landmarks(truth, label_tracks(truth, e), e))
        out["phones_label"][clip] = per_emotion[own]
        out["phones_only"][clip] = sum(w * per_emotion[e] for e, w in weights.items())
        out["voice_all"][clip] = encode(_landmarks(truth, voice_tracks(truth)))
    return out


def ceilings(
    predictions: Mapping[str, Mapping[str, np.ndarray]],
    codes: Mapping[str, np.ndarray],
    train_clips: Sequence[str],
    clip_sets: Mapping[str, Sequence[str]],
) -> pd.DataFrame:
    """Rows ``oracle, clips, n_clips, corr_frame, corr_time``: both readings of CORR of each
    oracle against the true codes, standardised with the training clips' statistics,
    over each named set of clips (e.g. ``{"test": [...], "all": [...]}``)."""
    train = np.concatenate([codes[c] for c in train_clips])
    mean, std = train.mean(axis=0), train.std(axis=0)
    std = np.where(std > 0, std, 1.0)
    rows = []
    for oracle, pred in predictions.items():
        for name, clips in clip_sets.items():
            p, t = [pred[c] for c in clips], [codes[c] for c in clips]
            rows.append({
                "oracle": oracle, "clips": name, "n_clips": len(clips),
                "corr_frame": corr_frame(p, t, mean=mean, std=std),
                "corr_time": corr_time(p, t, mean=mean, std=std),
            })  # fmt: skip
    return pd.DataFrame(rows)


def oracle_budget(
    truths: Mapping[str, Mapping],
    encode: Encoder,
    train_clips: Sequence[str],
    clip_sets: Mapping[str, Sequence[str]],
    codes: Mapping[str, np.ndarray] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(variance shares, ceilings)``: :func:`variance_shares` and :func:`ceilings`
    (``codes``: the clips' :func:`true_codes`, computed here when not given)."""
    if not truths:
        raise InputError("oracle_budget: no ground truth")
    missing = [c for c in train_clips if c not in truths]
    if missing:
        raise InputError(f"oracle_budget: training clips without ground truth: {missing[:5]}")
    codes = true_codes(truths, encode) if codes is None else codes
    shares = variance_shares(truths, encode, codes)
    predictions = oracle_codes(truths, encode, codes, train_clips)
    return shares, ceilings(predictions, codes, train_clips, clip_sets)


def switched_off(truth: Mapping, drivers: Sequence[str]) -> motion_mod.FaceTracks:
    """The clip's stored drivers with every one of ``drivers`` (:data:`ACCOUNT_DRIVERS`)
    switched off at once. Each is taken away as a part of the truth (the affect is the sum of
    its voice and unheard parts, the head the posture plus the voice's motion plus the rest),
    so switching several off composes."""
    t = truth_tracks(truth)
    n = len(t.affect)
    head, affect = t.head.copy(), t.affect.copy()
    changes: dict[str, object] = {}
    for driver in drivers:
        if driver == "phones":
            changes["phone_visemes"] = np.zeros_like(t.phone_visemes)
        elif driver == "label":
            head -= _arr(truth, "head_label") - _REST
            changes |= {"envelope": np.zeros(n), "articulation": 1.0}
        elif driver == "voice_affect":
            affect -= _arr(truth, "affect_voice")
            changes["loudness_gain"] = np.ones(n)
        elif driver == "voice_head":
            head -= _arr(truth, "head_voice") - _arr(truth, "head_label")
        elif driver == "head_brow_events":
            head -= t.head - _arr(truth, "head_voice")
            changes["brow"] = np.zeros(n)
        elif driver == "unheard_affect":
            affect -= _arr(truth, "affect_unheard")
        elif driver == "blinks":
            changes["blink"] = np.zeros(n)
        else:
            raise InputError(f"driver {driver!r}: use one of {', '.join(ACCOUNT_DRIVERS)}")
    return replace(t, head=head, affect=affect, **changes)


def driver_contributions(
    truths: Mapping[str, Mapping], encode: Encoder, drivers: Sequence[str] = ACCOUNT_DRIVERS
) -> dict[str, dict[str, np.ndarray]]:
    """``{driver: {clip: (F, D)}}``: each driver's part of each clip's codes, taken in the
    order of ``drivers`` so that the parts add up to the codes (less the face with every
    driver off): the codes with the first k drivers on minus those with the first k - 1 on.
    A driver's interaction with earlier ones is its own (the loudness gain's effect on the
    visemes counts to ``voice_affect``, not to ``phones``)."""
    out: dict[str, dict[str, np.ndarray]] = {d: {} for d in drivers}
    for clip, truth in truths.items():
        previous = encode(_landmarks(truth, switched_off(truth, drivers)))
        for k, driver in enumerate(drivers):
            current = encode(_landmarks(truth, switched_off(truth, drivers[k + 1 :])))
            out[driver][clip] = current - previous
            previous = current
    return out


def seed_averaged(paths: Sequence[str], names: Sequence[str]) -> dict[str, dict[str, np.ndarray]]:
    """``{"<input> <layout>": {clip: (F, D)}}``: the prediction files ``paths`` of the networks
    ``names`` (``<input>_<layout>_s<seed>``), averaged over the seeds of each input and layout."""
    from talkinghead.networks import parse_network

    groups: dict[str, list[dict[str, np.ndarray]]] = {}
    for path, name in zip(paths, names, strict=True):
        inp, layout, _ = parse_network(name)
        with np.load(path, allow_pickle=False) as data:
            groups.setdefault(f"{inp} {layout}", []).append({c: data[c] for c in data.files})
    return {
        key: {c: np.mean([run[c] for run in runs], axis=0) for c in runs[0]}
        for key, runs in groups.items()
    }


def recovered_shares(
    prediction: np.ndarray, contributions: Mapping[str, np.ndarray]
) -> dict[str, float]:
    """How much of each driver a prediction carries: ``prediction`` ``(N, D)`` regressed (least
    squares, with an intercept, per dimension) on every driver's contribution ``(N, D)`` at
    once; a driver's share is its gain, averaged over the dimensions weighted by the driver's
    variance there. 1: the prediction moves fully with the driver; 0: not at all."""
    names = list(contributions)
    y = np.asarray(prediction, dtype=float)
    c = np.stack([np.asarray(contributions[d], dtype=float) for d in names])  # (K, N, D)
    if c.shape[1:] != y.shape:
        raise InputError(f"recovered_shares: contributions {c.shape[1:]} vs prediction {y.shape}")
    variance = c.var(axis=1)  # (K, D)
    gains = np.zeros_like(variance)
    for j in range(y.shape[1]):
        live = variance[:, j] > 1e-12 * max(float(variance[:, j].max()), 1e-300)
        design = np.column_stack([np.ones(len(y)), c[live, :, j].T])
        coef, *_ = np.linalg.lstsq(design, y[:, j], rcond=None)
        gains[live, j] = coef[1:]
    weights = variance.sum(axis=1)
    return {
        d: float((gains[k] * variance[k]).sum() / weights[k]) if weights[k] > 0 else float("nan")
        for k, d in enumerate(names)
    }


def driver_account(
    predictions: Mapping[str, Mapping[str, np.ndarray]],
    contributions: Mapping[str, Mapping[str, np.ndarray]],
    codes: Mapping[str, np.ndarray],
    clips: Sequence[str],
) -> pd.DataFrame:
    """Rows ``predictor, driver, variance_share, recovered``: for each named prediction
    (``{name: {clip: (F, D)}}``, networks or oracles) and each driver, the driver's share of
    the true codes' variance over ``clips`` and the share of it the prediction recovers
    (:func:`recovered_shares`)."""
    stacked = {d: np.concatenate([per[c] for c in clips]) for d, per in contributions.items()}
    total = float(np.concatenate([codes[c] for c in clips]).var(axis=0).sum())
    width = next(iter(stacked.values())).shape[1]  # the shape part of the predicted codes
    rows = []
    for name, pred in predictions.items():
        y = np.concatenate([np.asarray(pred[c])[:, :width] for c in clips])
        shares = recovered_shares(y, stacked)
        for d in contributions:
            share = float(stacked[d].var(axis=0).sum()) / total if total > 0 else float("nan")
            rows.append({"predictor": name, "driver": d, "variance_share": share,
                         "recovered": shares[d]})  # fmt: skip
    return pd.DataFrame(rows)


def plot_account(account: pd.DataFrame, title: str = ""):
    """Figure: the recovered share of each driver (columns) by each predictor (rows)."""
    from matplotlib.figure import Figure

    table = account.pivot(index="predictor", columns="driver", values="recovered")
    table = table.loc[
        list(dict.fromkeys(account["predictor"])), list(dict.fromkeys(account["driver"]))
    ]
    share = account.drop_duplicates("driver").set_index("driver")["variance_share"]
    fig = Figure(figsize=(1.2 * table.shape[1] + 3, 0.42 * table.shape[0] + 1.6))
    ax = fig.subplots()
    image = ax.imshow(table.to_numpy(), cmap="RdBu", vmin=-1, vmax=1, aspect="auto")
    for (i, j), value in np.ndenumerate(table.to_numpy()):
        ax.text(j, i, f"{value:.2f}", ha="center", va="center", fontsize=7)
    labels = [f"{d}\n({share[d]:.0%} of var.)" for d in table.columns]
    ax.set_xticks(range(table.shape[1]), labels, fontsize=7)
    ax.set_yticks(range(table.shape[0]), table.index, fontsize=7)
    fig.colorbar(image, ax=ax, label="share of the driver recovered")
    ax.set_title(title, fontsize=8)
    fig.tight_layout()
    return fig


def budget_clips(
    clips: Sequence[str], split: Mapping[str, str]
) -> tuple[list[str], dict[str, list[str]]]:
    """``(training clips, clip sets)`` of the budget: the sets are the test clips and all."""
    train = [c for c in clips if split[c] == "train"]
    return train, {"test": [c for c in clips if split[c] == "test"], "all": list(clips)}


def plot_budget(shares: pd.DataFrame, table: pd.DataFrame, title: str = ""):
    """Figure: the drivers' variance shares (left) and each oracle's CORR (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    part = shares[shares["driver"] != "sum"]
    left.barh(part["driver"], part["share"], color="tab:blue")
    left.invert_yaxis()
    left.set_xlabel("share of shape-code variance")
    left.set_title("what drives the codes")
    width = 0.2
    groups = list(dict.fromkeys(table["clips"]))
    oracles = list(dict.fromkeys(table["oracle"]))
    x = np.arange(len(oracles))
    bars = [(g, s) for g in groups for s in ("corr_frame", "corr_time")]
    for k, (group, score) in enumerate(bars):
        rows = table[table["clips"] == group].set_index("oracle").loc[oracles]
        shift = (k - (len(bars) - 1) / 2) * width
        right.bar(x + shift, rows[score], width, label=f"{score} ({group})")
    right.set_xticks(x, oracles, rotation=15)
    right.set_ylim(0, 1.25)
    right.set_yticks(np.linspace(0, 1, 6))
    right.set_ylabel("CORR")
    right.set_title("best possible CORR from given information")
    right.legend(fontsize=7, loc="upper left", ncol=2)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
