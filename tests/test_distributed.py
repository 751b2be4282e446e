"""Multi-GPU training through torchrun (docs/multigpu.md), pinned down on the CPU: the
options, the ranks read from torchrun's variables, a seed and a GPU per rank, rank 0 alone
writing the run, and the one-line error without torchrun. No GPU or NCCL is needed: a rank
other than 0 is faked with torchrun's variables and a one-process gloo group."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.errors import BrachiaError
from brachia_cli.train import run as train_run
from brachia_cli.train.run import (
    Ranks,
    TrainConfig,
    build_env,
    distributed_ranks,
    process_ranks,
    rank_device,
    rank_seed,
)

TINY = ["--engine", "mujoco", "--num-envs", "2", "--threads", "1"]


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def files_under(path: Path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*") if p.is_file())


@pytest.fixture
def no_torchrun(monkeypatch):
    for name in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(name, raising=False)


@pytest.fixture
def fake_rank(monkeypatch, tmp_path, no_torchrun):
    """Make this process rank ``r`` of 2 as torchrun would, its process group a real gloo
    group of one (so rsl-rl's broadcast and all-reduce run, with no second process)."""

    def one_process_group(backend, ranks):
        assert backend == "gloo" and ranks.world_size == 2
        store = torch.distributed.FileStore(str(tmp_path / f"store-{ranks.rank}"), 1)
        torch.distributed.init_process_group("gloo", store=store, rank=0, world_size=1)

    def as_rank(r: int) -> None:
        monkeypatch.setenv("RANK", str(r))
        monkeypatch.setenv("LOCAL_RANK", str(r))
        monkeypatch.setenv("WORLD_SIZE", "2")

    monkeypatch.setattr(train_run, "init_process_group", one_process_group)
    return as_rank


def test_train_help_shows_device_distributed_and_envs_per_rank():
    out = " ".join(run("train", "--help").output.split())
    assert "--device TEXT" in out and "cpu, cuda, cuda:1 (default cpu" in out
    assert "--distributed" in out and "torchrun --nproc_per_node=GPUS -m brachia_cli.cli" in out
    assert "envs per process: with --distributed, each rank (GPU) runs this many" in out


def test_python_dash_m_runs_the_cli():
    result = subprocess.run([sys.executable, "-m", "brachia_cli.cli", "--version"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and "brachia" in result.stdout


def test_ranks_are_read_from_torchrun_variables(monkeypatch, no_torchrun):
    assert process_ranks() is None  # not launched by torchrun
    monkeypatch.setenv("WORLD_SIZE", "4")
    monkeypatch.setenv("RANK", "3")
    monkeypatch.setenv("LOCAL_RANK", "1")
    assert process_ranks() == Ranks(rank=3, local_rank=1, world_size=4)
    assert not process_ranks().writes and Ranks().writes
    assert distributed_ranks(TrainConfig(distributed=True)) == Ranks(3, 1, 4)
    monkeypatch.setenv("RANK", "4")
    with pytest.raises(BrachiaError, match="RANK=4, LOCAL_RANK=1, WORLD_SIZE=4"):
        process_ranks()
    monkeypatch.setenv("RANK", "x")
    with pytest.raises(BrachiaError, match="must be integers"):
        process_ranks()


def test_each_rank_gets_its_own_seed_and_the_gpu_of_its_local_rank():
    cfg = TrainConfig(seed=7, device="cuda", distributed=True)
    assert [rank_seed(cfg, Ranks(r, r % 2, 4)) for r in range(4)] == [7, 8, 9, 10]
    assert rank_device(cfg, Ranks(3, 1, 4)) == "cuda:1"
    assert rank_device(TrainConfig(device="cuda:1"), Ranks()) == "cuda:1"  # one process
    assert rank_device(TrainConfig(distributed=True), Ranks(1, 1, 2)) == "cpu"  # gloo
    with pytest.raises(BrachiaError, match="each rank takes cuda:LOCAL_RANK"):
        rank_device(TrainConfig(device="cuda:1", distributed=True), Ranks(0, 0, 2))
    with pytest.raises(BrachiaError, match="give cuda"):
        rank_device(TrainConfig(device="mps", distributed=True), Ranks(0, 0, 2))


@pytest.mark.parametrize("engine, engine_device", [("mujoco", "cpu"), ("pybullet", "cpu"),
                                                   ("mjx", "cuda:1")])
def test_the_engine_gets_the_device_only_if_it_is_not_a_cpu_engine(monkeypatch, engine,
                                                                   engine_device):
    seen = {}

    def recorder(robot, rewards, task, **kwargs):
        seen.update(kwargs, seed=task.seed)
        return "env"

    monkeypatch.setattr("brachia_cli.task.env.BrachiationEnv", recorder)
    cfg = TrainConfig(engine=engine, seed=5, device="cuda", distributed=True, num_envs=2)
    build_env(cfg, ranks=Ranks(rank=3, local_rank=1, world_size=4))
    assert seen["engine_config"].device == engine_device
    # the task stays on the CPU (built from the engines' numpy read-back); rsl-rl moves
    # what it needs to the policy's device
    assert seen["device"] == "cpu" and seen["seed"] == 8 and seen["num_envs"] == 2


def test_distributed_without_torchrun_is_one_line_showing_the_command(tmp_path, no_torchrun):
    result = run("train", "--distributed", *TINY, "--runs-dir", str(tmp_path))
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "not launched by torchrun" in result.output
    assert "torchrun --nproc_per_node=GPUS -m brachia_cli.cli train --distributed" in \
        result.output
    assert list(tmp_path.iterdir()) == []


def test_torchrun_without_distributed_is_refused(tmp_path, monkeypatch, no_torchrun):
    monkeypatch.setenv("WORLD_SIZE", "2")
    result = run("train", *TINY, "--runs-dir", str(tmp_path))
    assert result.exit_code == 2 and "add --distributed" in result.output


def test_cuda_without_a_gpu_is_a_clear_error(tmp_path, no_torchrun):
    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    result = run("train", *TINY, "--device", "cuda", "--runs-dir", str(tmp_path))
    assert result.exit_code == 2 and "torch sees no CUDA device" in result.output


def test_only_rank_0_writes_the_run(tmp_path, fake_rank):
    runs = tmp_path / "runs"
    args = ["train", "--distributed", *TINY, "--iterations", "2", "--save-interval", "1",
            "--runs-dir", str(runs), "--run-name", "d"]
    fake_rank(1)
    result = run(*args)
    assert result.exit_code == 0, result.output
    assert not (runs / "d").exists() or files_under(runs / "d") == []
    assert "finished" not in result.output and not torch.distributed.is_initialized()

    fake_rank(0)
    result = run(*args)
    assert result.exit_code == 0, result.output
    written = files_under(runs / "d")
    for name in ("config.yaml", "metrics.jsonl", "checkpoints/latest.pt",
                 "checkpoints/model_0.pt", "checkpoints/model_1.pt"):
        assert name in written
    assert any(name.startswith("events.out.tfevents") for name in written)
    config = yaml.safe_load((runs / "d" / "config.yaml").read_text())
    assert config["distributed"] is True and config["resolved"]["world_size"] == 2
    assert "finished: 2/2 iterations" in result.output


def test_every_rank_resumes_from_the_checkpoint_and_only_rank_0_writes(tmp_path, fake_rank):
    runs = tmp_path / "runs"
    fake_rank(0)
    assert run("train", "--distributed", *TINY, "--iterations", "1", "--runs-dir", str(runs),
               "--run-name", "r").exit_code == 0
    before = {name: (runs / "r" / name).read_bytes() for name in files_under(runs / "r")}
    fake_rank(1)
    result = run("train", "--distributed", "--resume", "r", "--runs-dir", str(runs),
                 "--iterations", "2", "--threads", "1")
    assert result.exit_code == 0, result.output
    after = {name: (runs / "r" / name).read_bytes() for name in files_under(runs / "r")}
    assert after == before  # read, not written
    fake_rank(0)
    result = run("train", "--distributed", "--resume", "r", "--runs-dir", str(runs),
                 "--iterations", "2", "--threads", "1")
    assert result.exit_code == 0, result.output
    ckpt = torch.load(runs / "r" / "checkpoints" / "latest.pt", weights_only=True)
    assert ckpt["iter"] == 1


def test_configs_saved_before_the_distributed_field_still_load(tmp_path, no_torchrun):
    assert TrainConfig.from_dict({"seed": 0}).distributed is False
    assert run("train", *TINY, "--iterations", "1", "--runs-dir", str(tmp_path),
               "--run-name", "old").exit_code == 0
    config_file = tmp_path / "old" / "config.yaml"
    saved = yaml.safe_load(config_file.read_text())
    assert saved["distributed"] is False and saved["device"] == "cpu"
    del saved["distributed"]  # as written before the field existed
    config_file.write_text(yaml.safe_dump(saved, sort_keys=False))
    result = run("train", "--resume", "old", "--runs-dir", str(tmp_path), "--iterations", "2")
    assert result.exit_code == 0, result.output


#: run by torchrun in each rank: brachia's CLI, the policy's parameters kept per rank
RANK_SCRIPT = """
import os, sys, torch
from rsl_rl.runners import OnPolicyRunner
learn, out = OnPolicyRunner.learn, sys.argv[1]
def keep_parameters(self, *args, **kwargs):
    learn(self, *args, **kwargs)
    torch.save({k: v.clone() for k, v in self.alg.actor.state_dict().items()},
               os.path.join(out, f"actor-{os.environ['RANK']}.pt"))
OnPolicyRunner.learn = keep_parameters
sys.argv = ["brachia", *sys.argv[2:]]
from brachia_cli.cli import main
main()
"""


@pytest.mark.slow
def test_two_gloo_processes_under_torchrun_train_one_policy(tmp_path):
    """A real 2-process torchrun on the CPU (gloo, ~25 s here): rsl-rl broadcasts the
    parameters and averages the gradients, so both ranks end with the same policy although
    their seeds differ; only rank 0 writes."""
    script = tmp_path / "rank.py"
    script.write_text(RANK_SCRIPT)
    runs = tmp_path / "runs"
    env = {k: v for k, v in os.environ.items() if k not in ("RANK", "LOCAL_RANK", "WORLD_SIZE")}
    result = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2",
         "--standalone", str(script), str(tmp_path), "train", "--distributed", *TINY,
         "--iterations", "2", "--runs-dir", str(runs), "--run-name", "g"],
        capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    actors = [torch.load(tmp_path / f"actor-{r}.pt", weights_only=True) for r in (0, 1)]
    assert actors[0].keys() == actors[1].keys()
    for name in actors[0]:
        assert torch.equal(actors[0][name], actors[1][name]), name
    rows = [json.loads(line) for line in (runs / "g" / "metrics.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in rows] == [0, 1]  # one writer, not two
    assert result.stdout.count("finished: 2/2 iterations") == 1
