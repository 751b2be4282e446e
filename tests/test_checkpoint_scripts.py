"""scripts/scan_checkpoints.py and scripts/start_fragility.py: which checkpoints a scan
measures, and the weight change they report; and the recipe's committed task files are
their runs' tasks."""

import copy

import pytest
import torch
import yaml
from conftest import load_script

from brachia_cli.policy import runs
from brachia_cli.policy.load import load_policy
from brachia_cli.task.config import TaskConfig, load_task_config

RESULTS = runs.PROJECT_ROOT / "docs" / "results"


def test_a_scan_takes_every_nth_iteration_and_the_latest(tmp_path):
    folder = tmp_path / "checkpoints"
    folder.mkdir()
    for i in (49, 99, 149, 199, 249, 299, 311):
        (folder / f"model_{i}.pt").write_bytes(b"")
    (folder / "latest.pt").write_bytes(b"")
    scan = load_script("scan_checkpoints")
    assert [i for i, _ in scan.checkpoints(tmp_path, 100)] == [99, 199, 299, 311]
    with pytest.raises(SystemExit, match="no checkpoints"):
        scan.checkpoints(tmp_path / "none", 100)


def test_the_weight_change_is_over_the_layers_only(robot):
    fragility = load_script("start_fragility")
    base = load_policy(RESULTS / "runs" / "wgrl11-optim-s0", robot)
    assert fragility.rms_change(base, base) == 0.0
    moved = copy.copy(base)
    moved.actor = copy.deepcopy(base.actor)
    with torch.no_grad():
        for p in fragility.layers(moved).values():
            p.add_(0.01)
        moved.actor.obs_normalizer._mean.add_(5.0)  # not a layer: not counted
    assert fragility.rms_change(moved, base) == pytest.approx(0.01, rel=1e-4)
    assert all(name.startswith("mlp.") for name in fragility.layers(base))


@pytest.mark.parametrize("task_file, run", [("task_finetune2.yaml", "wgrl9-finetune2-s0"),
                                            ("task_wgrl11_optim.yaml", "wgrl11-optim-s0"),
                                            ("task_wgrl11_optim.yaml", "wgrl15-swap-s3")])
def test_the_recipes_task_files_are_their_runs_tasks(task_file, run):
    config = yaml.safe_load((RESULTS / "runs" / run / "config.yaml").read_text())
    assert load_task_config(RESULTS / "configs" / task_file) == \
        TaskConfig.from_dict(config["task"])
