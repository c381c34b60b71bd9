"""Every shipped configuration validates against the schema; a wrong value is named."""

import copy

import pytest
import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import update_config, validate

from .conftest import REPO, default_config_with

SCHEMA = str(REPO / "config" / "schema.yaml")


def load(name):
    return yaml.safe_load((REPO / "config" / name).read_text())


def test_default_config_validates():
    validate(load("config.yaml"), SCHEMA)


def test_tiny_config_validates_over_the_default():
    config = load("config.yaml")
    update_config(config, load("tiny.yaml"))
    validate(config, SCHEMA)
    assert config["corpus"]["name"] == "tiny" and config["train"]["max_epochs"] < 10


def test_savee_config_states_only_the_corpus():
    """savee.yaml is merged over the default: the media format and every other setting are
    the default's; alone it is not a whole config."""
    over = load("savee.yaml")
    assert set(over) == {"corpus"} and over["corpus"]["kind"] == "savee"
    config = load("config.yaml")
    update_config(config, over)
    validate(config, SCHEMA)
    assert config["media"] == {"fps": 60, "sample_rate": 44100}
    assert config["corpus"]["speaker"] == "DC" and config["aam"] == load("config.yaml")["aam"]
    with pytest.raises(WorkflowError, match="'media' is a required property"):
        validate(over, SCHEMA)


def test_media_is_its_own_section():
    config = load("config.yaml")
    assert "fps" not in config["synthetic"] and "sample_rate" not in config["synthetic"]
    config["media"]["sample_rate"] = 4000
    with pytest.raises(WorkflowError, match="less than the minimum"):
        validate(config, SCHEMA)


@pytest.mark.parametrize(
    "section, key, value, message",
    [
        ("train", "archs", ["FBB"], "'FBB' is not one of"),
        ("acoustic", "f0_method", "yin", "'yin' is not one of"),
        ("split", "n_test", 0, "less than the minimum"),
        ("corpus", "kind", "voxceleb", "'voxceleb' is not one of"),
        ("aam", "n_shpe", 8, "Additional properties are not allowed"),
        ("acoustic", "variant", "htk", "'htk' is not one of"),
        ("synthesize", "features", "best", "'best' is not one of"),
        ("augment", "copies", -1, "less than the minimum"),
    ],
)
def test_wrong_values_are_rejected(section, key, value, message):
    config = copy.deepcopy(load("config.yaml"))
    config[section][key] = value
    with pytest.raises(WorkflowError, match=message):
        validate(config, SCHEMA)


def merged(**changes):
    """The default config with the tiny one over it, then ``section.key=value`` changes."""
    config = default_config_with("tiny.yaml")
    for dotted, value in changes.items():
        section, key = dotted.split("__")
        config[section][key] = value
    return config


TRAIN6 = [f"a{i}" for i in range(1, 7)]


@pytest.mark.parametrize(
    "changes, train, message",
    [
        ({"acoustic__f0_min": 400.0, "acoustic__f0_max": 60.0}, TRAIN6, "acoustic.f0_min"),
        ({"acoustic__f0_max": 9000.0}, TRAIN6, "acoustic.f0_max .* Nyquist"),
        ({"aam__max_iters": [20, 12, 5]}, TRAIN6, "aam.max_iters: 3 iteration counts for 2"),
        ({"aam__scales": [1.0, 0.5]}, TRAIN6, "aam.scales"),
        ({"aam__max_training_frames": 5}, TRAIN6, "aam.max_training_frames"),
        ({"synthetic__annotated_frames_per_clip": 1}, TRAIN6, "annotated_frames_per_clip"),
        ({}, ["a1"], "leave 1 training clip"),
        (
            {"acoustic__variant": "robust", "acoustic__f0_mode": "log_interp"},
            TRAIN6,
            "acoustic.variant 'robust' takes F0 in Hz: acoustic.f0_mode",
        ),
        ({"corpus__name": ".."}, TRAIN6, "corpus.name '..': names the folder results/<name>/"),
        ({"corpus__name": "."}, TRAIN6, r"corpus.name '\.'"),
    ],
)
def test_cross_field_problems_name_the_key(changes, train, message):
    from talkinghead.configcheck import check_config
    from talkinghead.errors import InputError

    config = merged(**changes)
    validate(config, SCHEMA)  # each value is fine on its own
    with pytest.raises(InputError, match=message):
        check_config(config, train)


def test_cuda_without_cuda_is_named(monkeypatch):
    import torch

    from talkinghead.configcheck import check_config
    from talkinghead.errors import InputError

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(InputError, match="train.device: 'cuda'"):
        check_config(merged(train__device="cuda"), TRAIN6)
    check_config(merged(), TRAIN6)  # the shipped settings pass


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"acoustic__f0_min": 500.0}, "acoustic.f0_min (500 Hz) must be below acoustic.f0_max"),
        ({"corpus__name": ".."}, "corpus.name '..': names the folder results/<name>/"),
    ],
    ids=["f0_min", "corpus name '..'"],
)
def test_dry_run_fails_with_the_key_named(tmp_path, changes, message):
    from .conftest import run_snakemake

    config = merged(**changes)
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump(config))
    proc = run_snakemake(tmp_path, "-n", configfile=cfg, timeout=300)
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    assert message in text, text[-2000:]
    assert "Traceback" not in text


def test_patience_is_one_number_or_one_per_feature_set():
    from talkinghead.errors import InputError
    from talkinghead.experiment import train_config

    settings = load("config.yaml")["train"]
    assert train_config(settings, "phonetic", 0.001, 0, 1).patience == 6
    assert train_config(settings, "acoustic", 0.001, 0, 1).patience == 10
    assert train_config(settings | {"patience": 4}, "phonetic", 0.001, 0, 1).patience == 4
    with pytest.raises(InputError, match="train.patience: no entry for input 'robust'"):
        train_config(settings, "robust", 0.001, 0, 1)
    config = copy.deepcopy(load("config.yaml"))
    config["train"]["patience"] = {"acoustic": 10}  # phonetic missing
    with pytest.raises(WorkflowError):
        validate(config, SCHEMA)


def test_automatic_landmarks_count_the_frames_to_annotate(tmp_path):
    """A SAVEE-layout corpus with a few hand annotations is enough under automatic landmarks
    (the rule annotates aam.export_frames frames); under manual ones it is refused."""
    from talkinghead.configcheck import check_config
    from talkinghead.errors import InputError

    folder = tmp_path / "Landmarks" / "DC" / "a01"
    folder.mkdir(parents=True)
    (folder / "00001.pts").write_text("")
    config = merged(corpus__kind="savee", corpus__root=str(tmp_path), corpus__speaker="DC")
    train = ["a01", "a02"]
    with pytest.raises(InputError, match="1 annotated training frames"):
        check_config(config, train)
    config["landmarks"]["source"] = "automatic"
    check_config(config, train)
    config["aam"]["export_frames"] = 3
    with pytest.raises(InputError, match="aam.export_frames: 3 annotated training frames"):
        check_config(config, train)
