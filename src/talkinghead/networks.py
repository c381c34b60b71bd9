"""The network inputs and the trained networks as data.

:data:`INPUTS` is every kind of network input: the feature set it reads, the acoustic feature
settings its networks record (the input kind decides the variant: ``acoustic`` the paper's
features, ``robust`` the recording-path-robust ones), whether it drops the emotion one-hot, the
feature set whose widths and learning rate it takes, and its training jobs' priority. The
workflow's ``{inp}`` wildcard (:func:`input_pattern`) and the rules' per-input settings are
read from it: adding an input is one entry here (and, for a new feature set, its features rule).

:func:`plan_networks` is one table, built from the workflow's ``train`` and ``synthesize``
config sections, that the rules (which networks to train, their widths and input delays, what
the export reads), the scripts and the evaluation read instead of recognising networks by
pieces of their names. A network's name is ``<input>_<layout>_s<seed>`` (``acoustic_BBF_s0``).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

from .errors import InputError


@dataclass(frozen=True)
class NetworkInput:
    """One kind of network input. ``features``: the feature set it reads (its folder under
    ``features/``); ``acoustic``: the acoustic feature settings its features are computed with
    and its checkpoints record, over the config's ``acoustic`` section (``variant``: ``paper``
    or ``robust``; the phoneme inputs record the paper's, unused); ``drop_emotion``: it leaves
    out the emotion one-hot; ``hyper``: the feature set whose widths, learning rate and
    patience its networks take (``None``: its own); ``priority``: its training jobs'
    scheduling priority (the wide phoneme networks take longest, so they start first);
    ``baseline_of``: it is a baseline of that input, trained in the layouts of
    ``train.phones_only`` wherever that input is trained."""

    features: str
    acoustic: Mapping = field(default_factory=lambda: {"variant": "paper"})
    drop_emotion: bool = False
    hyper: str | None = None
    priority: int = 0
    baseline_of: str | None = None

    @property
    def hyper_features(self) -> str:
        """The feature set whose widths and learning rate its networks take."""
        return self.hyper or self.features

    @property
    def variant(self) -> str:
        """The acoustic feature variant its networks record (``paper`` or ``robust``)."""
        return self.acoustic["variant"]


#: Every network input, in the order of the workflow's ``{inp}`` wildcard.
INPUTS: dict[str, NetworkInput] = {
    "acoustic": NetworkInput("acoustic", priority=11),
    "phonetic": NetworkInput("phonetic", priority=12),
    "phones": NetworkInput("phonetic", drop_emotion=True, priority=10, baseline_of="phonetic"),
    "robust": NetworkInput(
        "robust", {"variant": "robust", "f0_mode": "raw"}, hyper="acoustic", priority=11
    ),
    # issue 27's F0 ablation (talkinghead.acoustic.F0_INPUTS): the paper's rows with another
    # F0 column set, made from them, so they record the paper's settings; offline only
    "f0log": NetworkInput("f0log", hyper="acoustic", priority=11),
    "f0norm": NetworkInput("f0norm", hyper="acoustic", priority=11),
}
#: The inputs of issue 27's F0 ablation, in its order (:mod:`talkinghead.f0_ablation`).
F0_ABLATION_INPUTS = ("acoustic", "f0log", "f0norm")
#: The input of the paper's proposed networks: the causal (streaming) network reads it too.
PROPOSED = "acoustic"


def network_input(inp: str) -> NetworkInput:
    """The entry of :data:`INPUTS` for ``inp`` (an unknown one: :class:`InputError` naming the
    known ones)."""
    try:
        return INPUTS[inp]
    except KeyError:
        raise InputError(f"network input {inp!r}: expected one of {', '.join(INPUTS)}") from None


def input_pattern() -> str:
    """The regular expression of the workflow's ``{inp}`` wildcard: any input of :data:`INPUTS`."""
    return "|".join(map(re.escape, INPUTS))


def feature_settings(inp: str, acoustic: Mapping) -> dict:
    """The acoustic feature settings of input ``inp``'s features: the config's ``acoustic``
    section with the input's own settings over it (its variant; the robust set takes F0 in Hz)."""
    return dict(acoustic) | dict(network_input(inp).acoustic)


#: The paper's three layouts (Table 1), in its order; every other layout is the causal one.
PAPER_LAYOUTS = ("FBF", "BFF", "BBF")


@dataclass(frozen=True)
class Network:
    """One trained network. ``causal``: the streaming network (``train.causal``);
    ``evaluated``: scored in Table 1 (the evaluation's networks); ``exported``: one the model
    bundle is made from (the bidirectional ones it chooses from, or its causal one)."""

    input: str
    layout: str
    seed: int
    causal: bool = False
    evaluated: bool = True
    exported: bool = False

    @property
    def name(self) -> str:
        return network_name(self.input, self.layout, self.seed)


def network_name(inp: str, layout: str, seed: int) -> str:
    """``("acoustic", "BBF", 0)`` -> ``acoustic_BBF_s0``."""
    return f"{inp}_{layout}_s{int(seed)}"


def parse_network(name: str) -> tuple[str, str, int]:
    """``acoustic_BBF_s0`` -> ``("acoustic", "BBF", 0)``."""
    try:
        inp, layout, seed = name.rsplit("_", 2)
        return inp, layout, int(seed.removeprefix("s"))
    except ValueError:
        raise InputError(f"network name {name!r}: expected <input>_<layout>_s<seed>") from None


def plan_networks(train: dict, synthesize: dict | None = None) -> dict[str, Network]:
    """Every network the workflow trains, by name, in the workflow's order.

    From the ``train`` section: each of ``inputs`` x ``archs`` x ``seeds``; each baseline of
    :data:`INPUTS` (``phones``, of ``phonetic``) in the layouts ``phones_only`` where the
    input it is a baseline of is trained; the causal network (``causal.arch``,
    ``causal.seeds`` or else ``seeds``) on the :data:`PROPOSED` input. From ``synthesize``
    (``input``, ``robust_arch``): the networks the exported model is made from, those of the
    input ``synthesize.input``: its Table 1 networks and the first causal one where it is one
    of ``train.inputs`` (``acoustic``), else a pair trained for the export alone, seed 0, in
    the layouts ``robust_arch`` and ``causal.arch`` (``robust``). Without ``synthesize`` the
    export is the :data:`PROPOSED` input's.
    """
    causal = train.get("causal", {})
    export = (synthesize or {}).get("input", PROPOSED)
    network_input(export)
    trained = export in train["inputs"]
    table: dict[str, Network] = {}

    def add(net: Network) -> None:
        table.setdefault(net.name, net)

    for inp in train["inputs"]:
        for layout in train["archs"]:
            for seed in train["seeds"]:
                add(Network(inp, layout, seed, exported=trained and inp == export))
    for inp, spec in INPUTS.items():
        if spec.baseline_of in train["inputs"]:
            for layout in train.get("phones_only", []):
                for seed in train["seeds"]:
                    add(Network(inp, layout, seed))
    if causal.get("enabled"):
        for k, seed in enumerate(causal.get("seeds") or train["seeds"]):
            first = export == PROPOSED and k == 0
            add(Network(PROPOSED, causal["arch"], seed, causal=True, exported=first))
    if not trained:
        add(Network(export, synthesize["robust_arch"], 0, evaluated=False, exported=True))
        if causal.get("enabled") and export != PROPOSED:
            add(Network(export, causal["arch"], 0, True, evaluated=False, exported=True))
    return table


def exported(table: dict[str, Network]) -> tuple[list[str], list[str]]:
    """``(networks the export chooses from, its causal network (at most one))``, by name."""
    chosen = [n for n, net in table.items() if net.exported and not net.causal]
    return chosen, [n for n, net in table.items() if net.exported and net.causal][:1]


def lookup(table: dict[str, Network], name: str, causal_layout: str) -> Network:
    """The table's entry for ``name``; a network outside it (asked for by hand) is causal
    where its layout is ``causal_layout``."""
    if name in table:
        return table[name]
    inp, layout, seed = parse_network(name)
    return Network(inp, layout, seed, causal=layout == causal_layout, evaluated=False)
