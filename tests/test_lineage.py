"""scripts/lineage.py: the runs behind a policy and the samples they took."""

import pytest
import torch
import yaml
from conftest import load_script


def make_run(folder, init_from=None, envs=4, latest_iter=9, world=1):
    (folder / "checkpoints").mkdir(parents=True)
    config = {"num_envs": envs, "ppo": {"num_steps_per_env": 24}, "init_from": init_from,
              "resolved": {"world_size": world}}
    (folder / "config.yaml").write_text(yaml.safe_dump(config))
    torch.save({"iter": latest_iter}, folder / "checkpoints" / "latest.pt")
    return folder


def test_the_chain_counts_each_runs_iterations_up_to_the_checkpoint_used(tmp_path):
    lineage = load_script("lineage")
    scratch = make_run(tmp_path / "scratch", latest_iter=99)
    tuned = make_run(tmp_path / "tuned", init_from=str(scratch / "checkpoints" / "latest.pt"),
                     envs=8, latest_iter=500, world=2)
    rows = lineage.lineage(tuned / "checkpoints" / "model_199.pt")
    assert [r["iterations"] for r in rows] == [200, 100]  # model_199: 200; latest: 99 + 1
    assert [r["samples"] for r in rows] == [200 * 16 * 24, 100 * 4 * 24]
    assert rows[0]["envs"] == 16 and rows[1]["init_from"] is None
    assert [r["iterations"] for r in lineage.lineage(tuned)] == [501, 100]  # the run: latest


def test_a_folder_that_is_not_a_run_or_a_loop_is_named(tmp_path):
    lineage = load_script("lineage")
    with pytest.raises(SystemExit, match="no config.yaml"):
        lineage.lineage(tmp_path)
    loop = make_run(tmp_path / "loop")
    config = yaml.safe_load((loop / "config.yaml").read_text())
    config["init_from"] = str(loop)
    (loop / "config.yaml").write_text(yaml.safe_dump(config))
    with pytest.raises(SystemExit, match="loops"):
        lineage.lineage(loop)


def test_the_shipped_default_goes_back_to_a_run_from_scratch(capsys):
    lineage = load_script("lineage")
    from brachia_cli.policy.runs import PROJECT_ROOT

    assert lineage.main([str(PROJECT_ROOT / "policies" / "default")]) == 0
    out = capsys.readouterr().out
    assert "docs/results/runs/wgrl14-ft-s0" in out and "of the paper's 1.28 G" in out
    assert "wgrl14-scratch-s0" in out  # under runs/ here, its committed copy on a clone


def test_a_checkpoint_under_runs_is_found_in_its_committed_copy(tmp_path, monkeypatch):
    lineage = load_script("lineage")
    monkeypatch.setattr(lineage, "PROJECT_ROOT", tmp_path)
    committed = tmp_path / "docs" / "results" / "runs" / "scratch"
    committed.mkdir(parents=True)
    (committed / "config.yaml").write_text(yaml.safe_dump(
        {"num_envs": 4, "ppo": {"num_steps_per_env": 24}, "init_from": None}))
    torch.save({"iter": 9}, committed / "model_9.pt")
    tuned = make_run(tmp_path / "elsewhere" / "tuned",
                     init_from="runs/scratch/checkpoints/model_9.pt")
    monkeypatch.chdir(tmp_path / "elsewhere")  # no runs/ here: the run was not committed
    rows = lineage.lineage(tuned)
    assert [r["iterations"] for r in rows] == [10, 10]
    assert rows[1]["run"] == "docs/results/runs/scratch"
