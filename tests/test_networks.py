"""The network table: which networks the workflow trains, scores and exports."""

import pytest
import yaml

from talkinghead import networks
from talkinghead.errors import InputError

from .conftest import REPO


def default_sections():
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    return config["train"], config["synthesize"]


def test_default_table_is_the_papers_networks_baselines_and_the_robust_pair():
    train, synth = default_sections()
    table = networks.plan_networks(train, synth)
    evaluated = [n for n, net in table.items() if net.evaluated]
    assert evaluated[:3] == ["acoustic_FBF_s0", "acoustic_FBF_s1", "acoustic_FBF_s2"]
    assert len(evaluated) == 2 * 3 * 3 + 3 + 1  # six per seed, phones-only BBF, causal UUF
    assert evaluated[-1] == "acoustic_UUF_s0" and table["acoustic_UUF_s0"].causal
    assert not any(table[n].causal for n in evaluated[:-1])
    assert networks.exported(table) == (["robust_FBF_s0"], ["robust_UUF_s0"])
    assert not table["robust_FBF_s0"].evaluated and table["robust_UUF_s0"].causal


def test_paper_features_export_the_acoustic_networks_and_the_first_causal_one():
    train, synth = default_sections()
    train = train | {"causal": train["causal"] | {"seeds": [3, 4]}}
    table = networks.plan_networks(train, synth | {"input": "acoustic"})
    chosen, causal = networks.exported(table)
    assert chosen == [f"acoustic_{a}_s{s}" for a in ("FBF", "BFF", "BBF") for s in (0, 1, 2)]
    assert causal == ["acoustic_UUF_s3"] and "acoustic_UUF_s4" in table
    assert not any(n.startswith("robust") for n in table)


def test_no_phonetic_input_no_phones_baseline_no_causal_when_disabled():
    train, synth = default_sections()
    train = train | {"inputs": ["acoustic"], "causal": {"enabled": False, "arch": "UUF"}}
    table = networks.plan_networks(train, synth | {"input": "acoustic"})
    assert {net.input for net in table.values()} == {"acoustic"}
    assert not any(net.causal for net in table.values())
    assert networks.exported(table)[1] == []


def test_names_round_trip_and_a_bad_name_is_named():
    assert networks.parse_network("phones_BBF_s12") == ("phones", "BBF", 12)
    assert networks.network_name("phones", "BBF", "12") == "phones_BBF_s12"
    with pytest.raises(InputError, match="expected <input>_<layout>_s<seed>"):
        networks.parse_network("acoustic")


def test_lookup_outside_the_table_goes_by_the_causal_layout():
    table = networks.plan_networks(*default_sections())
    assert networks.lookup(table, "acoustic_BBF_s0", "UUF") is table["acoustic_BBF_s0"]
    extra = networks.lookup(table, "acoustic_UUF_s7", "UUF")
    assert extra.causal and not extra.evaluated and extra.seed == 7
    assert not networks.lookup(table, "robust_BBF_s0", "UUF").causal


def test_the_inputs_are_data_and_the_wildcard_is_made_from_them():
    assert networks.input_pattern() == "acoustic|phonetic|phones|robust|f0log|f0norm"
    assert "inp=networks.input_pattern()" in (REPO / "Snakefile").read_text()
    assert networks.network_input("phones").features == "phonetic"
    assert networks.network_input("phones").drop_emotion
    assert networks.network_input("robust").hyper_features == "acoustic"
    assert networks.network_input("acoustic").hyper_features == "acoustic"
    with pytest.raises(InputError, match="network input 'mfcc': expected one of acoustic"):
        networks.network_input("mfcc")


def test_the_input_decides_the_feature_variant():
    acoustic = yaml.safe_load((REPO / "config" / "config.yaml").read_text())["acoustic"]
    assert "variant" not in acoustic
    paper = networks.feature_settings("acoustic", acoustic)
    assert list(paper) == [*acoustic, "variant"] and paper["variant"] == "paper"
    robust = networks.feature_settings("robust", acoustic | {"f0_mode": "log_interp"})
    assert list(robust) == list(paper)  # same keys, same order: what checkpoints record
    assert (robust["variant"], robust["f0_mode"]) == ("robust", "raw")
    assert networks.network_input("robust").variant == "robust"
    assert networks.feature_settings("phonetic", acoustic) == paper


def test_an_input_added_as_data_is_planned_like_the_others(monkeypatch):
    """One entry in INPUTS is all the table needs: a second baseline of the phonetic input
    is trained in the phones-only layouts, and the exported model may read a new input."""
    train, synth = default_sections()
    extra = networks.NetworkInput("phonetic", drop_emotion=True, baseline_of="phonetic")
    monkeypatch.setitem(networks.INPUTS, "nolabel", extra)
    table = networks.plan_networks(train, synth)
    assert [n for n in table if n.startswith("nolabel")] == [
        f"nolabel_BBF_s{s}" for s in train["seeds"]
    ]
    assert networks.input_pattern().endswith("|robust|f0log|f0norm|nolabel")
    new = networks.NetworkInput("acoustic", {"variant": "robust"}, hyper="acoustic")
    monkeypatch.setitem(networks.INPUTS, "denoised", new)
    table = networks.plan_networks(train, synth | {"input": "denoised"})
    assert networks.exported(table) == (["denoised_FBF_s0"], ["denoised_UUF_s0"])
    with pytest.raises(InputError, match="network input 'nothing'"):
        networks.plan_networks(train, synth | {"input": "nothing"})


def test_the_schemas_input_choices_are_inputs_of_the_table():
    schema = yaml.safe_load((REPO / "config" / "schema.yaml").read_text())["properties"]
    train_inputs = schema["train"]["properties"]["inputs"]["items"]["enum"]
    exported = schema["synthesize"]["properties"]["input"]["enum"]
    for inp in train_inputs + exported:
        assert networks.network_input(inp).baseline_of is None, inp
    assert all(networks.network_input(i).features == i for i in train_inputs)
