"""Every shipped configuration validates against the schema; a wrong value is named."""

import copy

import pytest
import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import update_config, validate

from .conftest import REPO

SCHEMA = str(REPO / "config" / "schema.yaml")


def load(name):
    return yaml.safe_load((REPO / "config" / name).read_text())


@pytest.mark.parametrize("name", ["config.yaml", "savee.yaml"])
def test_full_configs_validate(name):
    validate(load(name), SCHEMA)


def test_tiny_config_validates_over_the_default():
    config = load("config.yaml")
    update_config(config, load("tiny.yaml"))
    validate(config, SCHEMA)
    assert config["corpus"]["name"] == "tiny" and config["train"]["max_epochs"] < 10


@pytest.mark.parametrize(
    "section, key, value, message",
    [
        ("train", "archs", ["FBB"], "'FBB' is not one of"),
        ("acoustic", "f0_method", "yin", "'yin' is not one of"),
        ("split", "n_test", 0, "less than the minimum"),
        ("corpus", "kind", "voxceleb", "'voxceleb' is not one of"),
        ("aam", "n_shpe", 8, "Additional properties are not allowed"),
    ],
)
def test_wrong_values_are_rejected(section, key, value, message):
    config = copy.deepcopy(load("config.yaml"))
    config[section][key] = value
    with pytest.raises(WorkflowError, match=message):
        validate(config, SCHEMA)
