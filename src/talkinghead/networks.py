"""The trained networks as data: each one's input, layout, seed, whether it is causal, whether
Table 1 scores it and whether the exported model chooses from it.

One table, built from the workflow's ``train`` and ``synthesize`` config sections, that the
rules (which networks to train, their widths and input delays, what the export reads), the
scripts and the evaluation read instead of recognising networks by pieces of their names.
A network's name is ``<input>_<layout>_s<seed>`` (``acoustic_BBF_s0``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import InputError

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

    From the ``train`` section: each of ``inputs`` x ``archs`` x ``seeds``; the phones-only
    baseline (input ``phones``, layouts ``phones_only``) where ``phonetic`` is an input; the
    causal network (``causal.arch``, ``causal.seeds`` or else ``seeds``) on the acoustic
    input. From ``synthesize`` (``features``, ``robust_arch``): which networks the exported
    model is made from: the acoustic Table 1 networks and the first causal one
    (``features: paper``), or a robust pair trained for it alone, seed 0 (``robust``).
    """
    synthesize = synthesize or {}
    causal = train.get("causal", {})
    robust = synthesize.get("features", "paper") == "robust"
    table: dict[str, Network] = {}

    def add(net: Network) -> None:
        table.setdefault(net.name, net)

    for inp in train["inputs"]:
        for layout in train["archs"]:
            for seed in train["seeds"]:
                add(Network(inp, layout, seed, exported=not robust and inp == "acoustic"))
    if "phonetic" in train["inputs"]:
        for layout in train.get("phones_only", []):
            for seed in train["seeds"]:
                add(Network("phones", layout, seed))
    first_causal = True
    if causal.get("enabled"):
        for seed in causal.get("seeds") or train["seeds"]:
            export = not robust and first_causal
            add(Network("acoustic", causal["arch"], seed, causal=True, exported=export))
            first_causal = False
    if robust:
        add(Network("robust", synthesize["robust_arch"], 0, evaluated=False, exported=True))
        if causal.get("enabled"):
            add(Network("robust", causal["arch"], 0, True, evaluated=False, exported=True))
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
