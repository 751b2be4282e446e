"""lab/scripts/keep_run.py: a run's record copied into the repository, with actor-only copies
that load and act as the full checkpoint does."""

import gzip
import json
import shutil

import pytest
import torch
from lab_scripts import LAB_RUNS, load_script

from brachia_cli.policy.load import ACTOR_DIM, load_policy

#: the shipped default's run: its record in the notebook, its checkpoint in policies/
RUN = LAB_RUNS / "wgrl17-stop-s3"


@pytest.fixture
def run(tmp_path, default_checkpoint):
    """A run directory as training leaves it, from the default's record and checkpoint
    (saved as its iteration 999)."""
    run = tmp_path / "runs" / "demo-s0"
    (run / "checkpoints").mkdir(parents=True)
    shutil.copyfile(RUN / "config.yaml", run / "config.yaml")
    lines = [json.dumps({"iteration": i, "bars_reached": float(i),
                         "episode": {"falls": 0.1 * i}}) for i in range(4)]
    (run / "metrics.jsonl").write_text("\n".join(lines) + "\n")
    shutil.copytree(RUN / "git", run / "git")
    checkpoint = torch.load(default_checkpoint, map_location="cpu", weights_only=False)
    checkpoint["iter"] = 999
    torch.save(checkpoint, run / "checkpoints" / "model_999.pt")
    shutil.copyfile(run / "checkpoints" / "model_999.pt", run / "checkpoints" / "latest.pt")
    return run


def test_the_record_keeps_an_actor_that_acts_as_the_full_checkpoint(run, tmp_path, robot):
    keep = load_script("keep_run")
    out = tmp_path / "kept"
    assert keep.main([str(run), "--out", str(out), "--actor", "999", "--latest",
                      "--window", "2"]) == 0
    kept = out / "demo-s0"
    assert (kept / "config.yaml").read_text() == (run / "config.yaml").read_text()
    assert (kept / "git" / "main.diff").is_file()
    assert gzip.decompress((kept / "metrics.jsonl.gz").read_bytes()) == \
        (run / "metrics.jsonl").read_bytes()
    assert not (kept / "metrics.jsonl").exists()  # the notebook keeps it compressed
    assert (kept / "latest.pt").read_bytes() == (run / "checkpoints" / "latest.pt").read_bytes()
    assert not (kept / "model_999.pt").exists()  # not asked for whole
    stats = (kept / "episode_stats.txt").read_text().splitlines()
    assert stats == ["metrics/bars_reached 4 0.500 2.500", "Episode/falls 4 0.050 0.250"]

    actor = torch.load(kept / "actor" / "model_999.pt", weights_only=False)
    assert "optimizer_state_dict" not in actor and "critic_state_dict" not in actor
    assert actor["iter"] == 999
    obs = torch.randn(5, ACTOR_DIM)
    full = load_policy(run / "checkpoints" / "model_999.pt", robot)
    small = load_policy(kept / "actor" / "model_999.pt", robot)
    assert torch.equal(small.act(obs), full.act(obs))
    assert small.target_speed_ratio == full.target_speed_ratio == 0.5


def test_a_missing_iteration_is_named_and_nothing_is_written(run, tmp_path):
    keep = load_script("keep_run")
    out = tmp_path / "kept"
    with pytest.raises(SystemExit, match=r"model_123\.pt: no such file"):
        keep.main([str(run), "--out", str(out), "--actor", "123"])
    assert not out.exists()
    with pytest.raises(SystemExit, match="not a run directory"):
        keep.main([str(tmp_path), "--out", str(out)])


def test_a_latest_that_another_run_started_from_is_not_replaced(run, tmp_path):
    keep = load_script("keep_run")
    out = tmp_path / "kept"
    keep.main([str(run), "--out", str(out), "--latest"])
    child = out / "child-s1"
    child.mkdir()
    (child / "config.yaml").write_text(f"init_from: lab/runs/{run.name}/latest.pt\n")
    before = (out / run.name / "latest.pt").read_bytes()
    with pytest.raises(SystemExit, match=r"latest\.pt: the start of child-s1"):
        keep.main([str(run), "--out", str(out), "--latest"])
    assert (out / run.name / "latest.pt").read_bytes() == before
    keep.main([str(run), "--out", str(out), "--full", "999"])  # under its iteration: kept
    assert (out / run.name / "model_999.pt").is_file()


def test_a_kept_run_goes_back_under_runs_with_its_best_and_resumes_from_latest(run, tmp_path):
    """keep_run.py --latest --best, then resume_run.py: the run folder training resumes
    from, its metrics plain again, latest.pt and the best so far in checkpoints/."""
    ckpts = run / "checkpoints"
    shutil.copyfile(ckpts / "model_999.pt", ckpts / "best.pt")
    (ckpts / "best.json").write_text(json.dumps({"iteration": 999, "bars_reached_mean": 3.0}))
    keep, resume = load_script("keep_run"), load_script("resume_run")
    out = tmp_path / "kept"
    assert keep.main([str(run), "--out", str(out), "--latest", "--best"]) == 0
    kept = out / "demo-s0"
    assert (kept / "best.pt").read_bytes() == (ckpts / "best.pt").read_bytes()
    back = resume.restore(kept, tmp_path / "again" / "demo-s0")
    assert (back / "metrics.jsonl").read_bytes() == (run / "metrics.jsonl").read_bytes()
    for name in ("latest.pt", "best.pt", "best.json"):
        assert (back / "checkpoints" / name).read_bytes() == (ckpts / name).read_bytes()
    assert resume.iteration_of(back) == 3
    # an existing run folder as far along is not replaced, unless forced
    with pytest.raises(SystemExit, match="already at iteration 3"):
        resume.restore(kept, back)
    assert resume.restore(kept, back, force=True) == back
    # a record kept without latest.pt cannot be resumed: one line naming the file
    (kept / "latest.pt").unlink()
    with pytest.raises(SystemExit, match="latest.pt: no such file"):
        resume.restore(kept, tmp_path / "third" / "demo-s0")
