"""lab/scripts/lineage.py: the runs behind a policy and the samples they took."""

import json

import pytest
import torch
import yaml
from lab_scripts import REPO, load_script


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
    assert lineage.main([str(REPO / "policies" / "default")]) == 0
    out = capsys.readouterr().out
    assert "lab/runs/wgrl14-ft-s0" in out and "of the paper's 1.28 G" in out
    assert "wgrl14-scratch-s0" in out  # under runs/ here, its record in the notebook
    assert "11266 iterations" in out  # the seven runs, with no checkpoint file among them


def test_a_checkpoint_under_runs_is_found_in_the_notebooks_record(tmp_path, monkeypatch):
    """The notebook keeps no checkpoints: a model_N.pt gives its iteration by name, a
    latest.pt by checkpoints.json; paths saved under docs/results/ (the notebook's old
    place) are found under lab/."""
    lineage = load_script("lineage")
    monkeypatch.setattr(lineage, "REPO", tmp_path)
    kept = tmp_path / "lab" / "runs"
    for name in ("scratch", "middle"):
        (kept / name).mkdir(parents=True)
        (kept / name / "config.yaml").write_text(yaml.safe_dump(
            {"num_envs": 4, "ppo": {"num_steps_per_env": 24},
             "init_from": "runs/scratch/checkpoints/model_9.pt" if name == "middle" else None}))
    (kept / "middle" / "checkpoints.json").write_text(json.dumps(
        {"checkpoints": [{"file": "latest.pt", "iter": 29}]}))
    tuned = make_run(tmp_path / "elsewhere" / "tuned",
                     init_from="/other/machine/docs/results/runs/middle/latest.pt")
    monkeypatch.chdir(tmp_path / "elsewhere")  # no runs/ here: the runs were not kept whole
    rows = lineage.lineage(tuned)
    assert [r["iterations"] for r in rows] == [10, 30, 10]
    assert [r["run"] for r in rows[1:]] == ["lab/runs/middle", "lab/runs/scratch"]
    (kept / "middle" / "checkpoints.json").unlink()
    with pytest.raises(SystemExit, match="does not record it"):
        lineage.lineage(tuned)


def test_a_start_checkpoint_copied_out_of_its_run_counts_for_that_run(tmp_path, monkeypatch):
    """A shipped policy's folder holding the checkpoint it started from: the start counts
    for the run the checkpoint's own record names, not for the policy."""
    lineage = load_script("lineage")
    monkeypatch.setattr(lineage, "REPO", tmp_path)
    scratch = tmp_path / "lab" / "runs" / "scratch"
    scratch.mkdir(parents=True)
    (scratch / "config.yaml").write_text(yaml.safe_dump(
        {"num_envs": 4, "ppo": {"num_steps_per_env": 24}, "init_from": None,
         "run_name": "scratch"}))
    policy = make_run(tmp_path / "policies" / "tuned", init_from="init.pt")  # beside it
    config = yaml.safe_load((policy / "config.yaml").read_text())
    (policy / "config.yaml").write_text(yaml.safe_dump({**config, "run_name": "tuned"}))
    torch.save({"iter": 49, "infos": {"train_config": {"run_name": "scratch"}}},
               policy / "init.pt")
    monkeypatch.chdir(tmp_path)
    rows = lineage.lineage(policy)
    assert [(r["run"], r["iterations"]) for r in rows] == [("policies/tuned", 10),
                                                           ("lab/runs/scratch", 50)]
