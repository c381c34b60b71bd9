"""A run's fingerprint, stage by stage, and its comparison with a committed reference run.

A snapshot (:func:`snapshot`) records, for each stage of the DAG in order (corpus audio,
landmarks, features, codes, predictions), one short digest per output item (a file, or a
folder taken as all its files) and a numeric summary of it, plus the Table 1 values per
network and seed. Digests of arrays are taken over their contents (name, dtype, shape, bytes),
not over the container, so an ``.npz`` rewritten with the same arrays (zip time stamps differ)
counts as the same. The summary (mean and root mean square over every number of the item)
says by how much an item that differs has moved. ``numerics`` records the numeric code paths
the networks were trained under (:func:`talkinghead.numerics.record`, read from the training
checkpoints), so that a comparison can tell whether a difference can come from the CPU.

:func:`compare` names the first stage whose items differ, how many of them, and the largest
relative change of their summaries; then how far each Table 1 value moved. A reference that is
absent, or made from another corpus, gives status ``"no reference"``, not a failure.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from talkinghead.errors import InputError
from talkinghead.io import check_header, file_header, write_text_atomic

FORMAT = "talkinghead-reference"
VERSION = 1
DIGEST_CHARS = 16


def _arrays(path: Path) -> list[tuple[str, np.ndarray]]:
    if path.suffix == ".npy":
        return [("", np.load(path, allow_pickle=False))]
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as data:
            return [(name, data[name]) for name in sorted(data.files)]
    return []


def _text_numbers(raw: bytes) -> np.ndarray:
    numbers = []
    for token in raw.decode("utf-8", errors="replace").split():
        try:
            numbers.append(float(token.strip("{}(),")))
        except ValueError:
            continue
    return np.asarray(numbers, dtype=np.float64)


def _wav_samples(raw: bytes) -> np.ndarray:
    import io

    import soundfile as sf

    samples, _ = sf.read(io.BytesIO(raw), dtype="float64", always_2d=True)
    return samples.ravel()


def file_fingerprint(path: str | os.PathLike, digest=None) -> np.ndarray:
    """Feed one file's contents into ``digest`` (a hashlib object); return its numbers.

    Arrays (``.npy``, ``.npz``) are hashed by name, dtype, shape and bytes; other files by
    their bytes. The numbers (for the summary) are the arrays' numeric values, a ``.wav``'s
    samples, or the numbers written in a text file (e.g. landmark ``.pts``).
    """
    path = Path(path)
    digest = digest if digest is not None else hashlib.sha256()
    arrays = _arrays(path)
    if arrays:
        values = []
        for name, array in arrays:
            digest.update(f"{name}|{array.dtype.str}|{array.shape}|".encode())
            digest.update(np.ascontiguousarray(array).tobytes())
            if array.dtype.kind in "biuf":
                values.append(np.asarray(array, dtype=np.float64).ravel())
        return np.concatenate(values) if values else np.zeros(0)
    raw = path.read_bytes()
    digest.update(raw)
    if path.suffix.lower() == ".wav":
        return _wav_samples(raw)
    if path.suffix.lower() in (".pts", ".lab", ".txt", ".tsv", ".csv"):
        return _text_numbers(raw)
    return np.zeros(0)


def item_fingerprint(path: str | os.PathLike) -> dict[str, object]:
    """``{"digest", "n", "mean", "rms"}`` of a file, or of a folder's files (sorted, with their
    relative names)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"reference: {path} does not exist")
    digest = hashlib.sha256()
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    numbers = []
    for f in files:
        if path.is_dir():
            digest.update(f"{f.relative_to(path)}|".encode())
        numbers.append(file_fingerprint(f, digest))
    values = np.concatenate(numbers) if numbers else np.zeros(0)
    finite = values[np.isfinite(values)]
    return {
        "digest": digest.hexdigest()[:DIGEST_CHARS],
        "n": int(values.size),
        "mean": float(finite.mean()) if finite.size else 0.0,
        "rms": float(np.sqrt(np.mean(finite**2))) if finite.size else 0.0,
    }


def item_key(path: str | os.PathLike) -> str:
    """An item's name in a snapshot: its folder and its own name (``acoustic/a1.npy``), the same
    wherever the run lives."""
    return "/".join(Path(path).parts[-2:])


def training_numerics(checkpoints: Sequence[str | os.PathLike]) -> dict | None:
    """The numeric paths the training checkpoints record (their meta's ``numerics``), when they
    all record the same; None when one records none; InputError naming two that disagree."""
    import torch

    found: dict[str, str] = {}
    for path in checkpoints:
        payload = torch.load(path, map_location="cpu", weights_only=True)
        record = (payload.get("meta") or {}).get("numerics")
        if not record:
            return None
        found.setdefault(json.dumps(record, sort_keys=True), str(path))
    if len(found) > 1:
        first, second = list(found.values())[:2]
        raise InputError(
            f"reference: {first} and {second} were trained under different numeric paths; "
            "rerun the training with one setting of TALKINGHEAD_NUMERIC_PIN"
        )
    return json.loads(next(iter(found))) if found else None


def snapshot(
    stages: Mapping[str, Sequence[str | os.PathLike]],
    corpus: str,
    table: Sequence[Mapping] | None = None,
    numerics: Mapping | None = None,
) -> dict[str, object]:
    """The fingerprint of a run: ``stages`` (name -> output paths, in the DAG's order), the
    Table 1 values ``table`` (rows with ``network`` and scores) and the training's numeric
    paths ``numerics`` (:func:`training_numerics`)."""
    out: dict[str, object] = file_header(FORMAT, VERSION, corpus=corpus)
    out["numerics"] = dict(numerics) if numerics else None
    out["order"] = list(stages)
    out["stages"] = {
        name: {item_key(p): item_fingerprint(p) for p in paths} for name, paths in stages.items()
    }
    out["table1"] = [dict(row) for row in (table or [])]
    return out


def read_reference(path: str | os.PathLike) -> dict | None:
    """A reference written by :func:`write_snapshot`, or None when there is no such file."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not a reference file ({exc})") from exc
    return check_header(data, FORMAT, VERSION, str(path), "record a new reference")


def write_snapshot(path: str | os.PathLike, data: Mapping) -> None:
    """Write a snapshot as JSON (sorted keys, one item a line), atomically."""
    write_text_atomic(path, json.dumps(data, indent=1, sort_keys=True) + "\n")


def _relative(a: float, b: float) -> float:
    scale = max(abs(a), abs(b), 1e-12)
    return abs(a - b) / scale


def compare_stage(reference: Mapping, current: Mapping) -> dict[str, object]:
    """Items of one stage that are missing, extra or differ, with the largest relative change
    of a differing item's mean or RMS."""
    missing = sorted(set(reference) - set(current))
    extra = sorted(set(current) - set(reference))
    changed, largest = [], 0.0
    for name in sorted(set(reference) & set(current)):
        ref, cur = reference[name], current[name]
        if ref["digest"] != cur["digest"]:
            changed.append(name)
            change = max(_relative(ref["mean"], cur["mean"]), _relative(ref["rms"], cur["rms"]))
            largest = max(largest, change if ref["n"] == cur["n"] else float("inf"))
    return {
        "n_items": len(reference),
        "missing": missing,
        "extra": extra,
        "changed": changed,
        "largest_relative_change": largest,
        "same": not (missing or extra or changed),
    }


def compare_table(
    reference: Sequence[Mapping],
    current: Sequence[Mapping],
    spread: Mapping[str, Mapping[str, float]] | None = None,
) -> list[dict]:
    """Per network and score: the reference value, ours, the difference and, where ``spread``
    (network -> score -> SD over seeds of its Table 1 row) has it, that SD."""
    ref = {r["network"]: r for r in reference}
    rows = []
    for row in current:
        old = ref.get(row["network"])
        if old is None:
            continue
        for key, value in row.items():
            if key == "network" or not isinstance(value, int | float):
                continue
            if isinstance(old.get(key), int | float):
                rows.append(
                    {
                        "network": row["network"],
                        "score": key,
                        "reference": old[key],
                        "ours": value,
                        "difference": value - old[key],
                        "seed_sd": (spread or {}).get(row["network"], {}).get(key, float("nan")),
                    }
                )
    return rows


#: The Table 1 scores a snapshot records per network and seed.
SCORES = ("corr_frame", "corr_time", "rmse")


def network_scores(per_clip) -> list[dict]:
    """Table 1 values per network and seed for :func:`snapshot`: the mean over the test clips of
    each of :data:`SCORES`; ``per_clip``: a DataFrame with ``network`` and those columns, in
    the order its networks first appear."""
    table = per_clip.groupby("network", sort=False)[list(SCORES)].mean().reset_index()
    return table.to_dict("records")


def seed_spread(networks: Sequence[str], table1) -> dict[str, dict[str, float]]:
    """network -> score -> SD over seeds of the network's Table 1 row, for :func:`compare`;
    ``table1``: Table 1 with ``input``, ``arch`` and ``<score>_seed_sd`` columns (networks
    without a row are left out)."""
    from talkinghead.networks import parse_network

    rows = table1.set_index(["input", "arch"])
    spread = {}
    for name in networks:
        inp, arch, _ = parse_network(name)
        if (inp, arch) in rows.index:
            spread[name] = {s: float(rows.loc[(inp, arch), f"{s}_seed_sd"]) for s in SCORES}
    return spread


def compare(
    reference: Mapping | None,
    current: Mapping,
    spread: Mapping[str, Mapping[str, float]] | None = None,
) -> dict[str, object]:
    """Compare a run's :func:`snapshot` with a reference one (None: there is none); ``spread``:
    see :func:`compare_table`.

    Returns ``status`` (``"no reference"``, ``"same"``, ``"differs"``), ``first_stage`` (the
    first stage, in the DAG's order the reference records, whose items differ; None if none),
    ``stages`` (per stage: :func:`compare_stage`), ``table1`` (:func:`compare_table`) and
    ``numerics`` (:func:`talkinghead.numerics.compare_records`: can a difference come from the
    CPU?) and ``summary`` (a line).
    """
    from talkinghead.numerics import compare_records

    corpus = current.get("corpus")
    if reference is None or reference.get("corpus") != corpus:
        why = "absent" if reference is None else f"made for corpus {reference.get('corpus')!r}"
        return {
            "status": "no reference",
            "first_stage": None,
            "stages": {},
            "table1": [],
            "numerics": None,
            "summary": f"no reference for this corpus ({corpus!r}): the reference file is {why}",
        }
    stages = {}
    for name in reference.get("order", list(reference["stages"])):
        stages[name] = compare_stage(reference["stages"][name], current["stages"].get(name, {}))
    first = next((name for name, result in stages.items() if not result["same"]), None)
    table = compare_table(reference.get("table1", []), current.get("table1", []), spread)
    cpu = compare_records(reference.get("numerics"), current.get("numerics"))
    if first is None:
        summary = "every stage's outputs are identical to the reference run's"
    else:
        r = stages[first]
        summary = (
            f"first stage that differs: {first} ({len(r['changed'])} of {r['n_items']} items "
            f"changed, {len(r['missing'])} missing, {len(r['extra'])} extra; largest relative "
            f"change of an item's mean or RMS {r['largest_relative_change']:.3g})"
        )
    if table:
        worst = max(table, key=lambda row: abs(row["difference"]))
        summary += (
            f"; largest Table 1 change {worst['difference']:+.4f} "
            f"({worst['network']} {worst['score']})"
        )
        judged = [r for r in table if np.isfinite(r["seed_sd"])]
        if judged:
            outside = sum(abs(r["difference"]) > 2 * r["seed_sd"] for r in judged)
            summary += f"; {outside} of {len(judged)} values moved more than 2 seed SDs"
    summary += f"; numeric paths: {cpu['why']}"
    return {
        "status": "same" if first is None else "differs",
        "first_stage": first,
        "stages": stages,
        "table1": table,
        "numerics": cpu,
        "summary": summary,
    }


def comparison_markdown(result: Mapping, reference_path: str) -> str:
    """The comparison as a short Markdown page: the summary, then one line per stage."""
    lines = [f"Comparison with the reference run `{reference_path}`", "", result["summary"], ""]
    if result["stages"]:
        lines += ["| stage | items | changed | missing | extra | largest relative change |"]
        lines += ["|---|---|---|---|---|---|"]
        for name, r in result["stages"].items():
            lines.append(
                f"| {name} | {r['n_items']} | {len(r['changed'])} | {len(r['missing'])} "
                f"| {len(r['extra'])} | {r['largest_relative_change']:.3g} |"
            )
    if result["table1"]:
        lines += ["", "| network | score | reference | ours | difference | seed SD |"]
        lines += ["|---|---|---|---|---|---|"]
        for r in result["table1"]:
            lines.append(
                f"| {r['network']} | {r['score']} | {r['reference']:.4f} | {r['ours']:.4f} "
                f"| {r['difference']:+.4f} | {r['seed_sd']:.4f} |"
            )
    return "\n".join(lines) + "\n"
