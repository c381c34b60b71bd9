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
        ("synthesize", "input", "phonetic", "'phonetic' is not one of"),
        ("synthetic", "affect", {"coupling": 1.5}, "greater than the maximum"),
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
        ({"acoustic__variant": "robust"}, "acoustic.variant is no longer a config key"),
    ],
    ids=["f0_min", "corpus name '..'", "removed acoustic.variant"],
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


REMOVED = [
    ("acoustic", "variant", "robust", "the network input decides the feature set"),
    ("synthesize", "features", "paper", "use synthesize.input: robust"),
    ("coupling_sweep", "rho", [0.0, 1.0], "use coupling_sweep.coupling"),
]


@pytest.mark.parametrize("section, key, value, instead", REMOVED, ids=[r[1] for r in REMOVED])
def test_a_removed_key_is_one_line_naming_what_replaced_it(section, key, value, instead):
    """The schema lets a key of an older config through, and the check at start names it and
    its replacement (not a schema error about additional properties)."""
    from talkinghead.configcheck import REMOVED_KEYS, check_config, check_removed_keys
    from talkinghead.errors import InputError

    assert (section, key) in REMOVED_KEYS
    config = merged(**{f"{section}__{key}": value})
    validate(config, SCHEMA)
    message = f"{section}.{key} is no longer a config key: .*{instead}"
    with pytest.raises(InputError, match=message) as err:
        check_removed_keys(config)
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match=message):
        check_config(config, TRAIN6)


def test_no_shipped_config_holds_a_removed_key():
    from talkinghead.configcheck import check_removed_keys

    for overlays in ((), ("tiny.yaml",), ("savee.yaml",), ("automatic.yaml",)):
        check_removed_keys(default_config_with(*overlays))


def test_the_coupling_default_is_written_once():
    """synthetic.affect's defaults live in talkinghead.simulated.affect.Couplings alone: the
    schema sets none, the shipped configs state none, config/README.md quotes the same."""
    from talkinghead.simulated.affect import Couplings

    config = load("config.yaml")
    assert "affect" not in config["synthetic"]
    affect = yaml.safe_load((REPO / "config" / "schema.yaml").read_text())["properties"]
    affect = affect["synthetic"]["properties"]["affect"]["properties"]
    assert list(affect) == list(Couplings().as_config())
    assert not any("default" in spec for spec in affect.values())
    validate(config, SCHEMA)  # the validated config gains no affect defaults either
    assert "affect" not in config["synthetic"]
    readme = (REPO / "config" / "README.md").read_text()
    for key, value in Couplings().as_config().items():
        shown = str(value).lower() if isinstance(value, bool) else f"{value:g}"
        assert f"| `affect.{key}` | {shown} |" in readme, key


def test_patience_is_one_number_or_one_per_feature_set():
    from talkinghead.errors import InputError
    from talkinghead.training import train_config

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
