"""lab/scripts/scan_checkpoints.py and lab/scripts/start_fragility.py: which checkpoints a scan
measures, and the weight change they report; and the recipe's task files in the notebook
are the tasks of the default's lineage runs."""

import copy

import pytest
import torch
import yaml
from lab_scripts import LAB_RUNS, REPO, load_script

from brachia_cli.policy.load import load_policy
from brachia_cli.task.config import TaskConfig, load_task_config

CONFIGS = REPO / "lab" / "configs"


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


def test_the_weight_change_is_over_the_layers_only(robot, default_checkpoint):
    fragility = load_script("start_fragility")
    base = load_policy(default_checkpoint, robot)
    assert fragility.rms_change(base, base) == 0.0
    moved = copy.copy(base)
    moved.actor = copy.deepcopy(base.actor)
    with torch.no_grad():
        for p in fragility.layers(moved).values():
            p.add_(0.01)
        moved.actor.obs_normalizer._mean.add_(5.0)  # not a layer: not counted
    assert fragility.rms_change(moved, base) == pytest.approx(0.01, rel=1e-4)
    assert all(name.startswith("mlp.") for name in fragility.layers(base))


@pytest.mark.parametrize("task_file, run", [
    ("task_wgrl11_optim.yaml", "wgrl15-swap-s3"),
    ("task_wgrl11_optim.yaml", "wgrl15-vel5lr-s0"),
    ("task_wgrl16_bound05.yaml", "wgrl16-bound05-s0"),
    ("task_wgrl16_bound05.yaml", "wgrl17-lr2e4-s1"),
    ("task_wgrl17_bound05_peak_stop.yaml", "wgrl17-stop-s3"),
])
def test_the_recipes_task_files_are_their_runs_tasks(task_file, run):
    config = yaml.safe_load((LAB_RUNS / run / "config.yaml").read_text())
    assert load_task_config(CONFIGS / task_file) == TaskConfig.from_dict(config["task"])
