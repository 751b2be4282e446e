"""``brachia train`` and ``brachia ablate``: parsing only; the work is in brachia_cli.train."""

from __future__ import annotations

import itertools
import os
from dataclasses import replace
from pathlib import Path

import click
import yaml
from click.core import ParameterSource
from rich.console import Console

from brachia_cli.commands.options import engine_option
from brachia_cli.errors import BrachiaError
from brachia_cli.resources import PACKAGE_DIR
from brachia_cli.task.config import R_POS_VARIANTS, TaskConfig, load_task_config

console = Console()

#: the task and reward files bundled with brachia (beside the default, wgrl.yaml)
TASK_CONFIGS = PACKAGE_DIR / "task" / "configs"
#: ``brachia train --quick``: the first stage of the shipped default's recipe at small
#: scale; what it measured, and when, is in docs/training.md. A command-line option wins.
QUICK = {
    "engine": "mujoco", "num_envs": 128, "iterations": 150,
    "task_config": str(TASK_CONFIGS / "quickstart_task.yaml"),
    "reward_config": str(TASK_CONFIGS / "quickstart_rewards.yaml"),
}
#: the recipe ``brachia train`` runs when given none of :data:`ONE_CONFIG_OPTIONS`
DEFAULT_RECIPE = "default"
#: options that describe one training config (the paper's two stages over it) rather
#: than how a run runs: any of them, without --recipe, trains that config and no recipe
ONE_CONFIG_OPTIONS = ("reward_config", "task_config", "ablation", "iterations",
                      "stage1_iterations", "init_from", "init_optimizer", "reset_std",
                      "init_std", "entropy_coef", "learning_rate", "lr_schedule",
                      "threshold_start", "bound_loss", "bound_margin", "symmetry")
#: of those, the ones a recipe's stages set: refused with --recipe
RECIPE_SETS = ("reward_config", "task_config", "stage1_iterations", "init_from",
               "init_optimizer", "reset_std", "init_std", "entropy_coef", "learning_rate",
               "lr_schedule", "threshold_start")


def _check_choices(reward: str, engine: str) -> None:
    if reward not in R_POS_VARIANTS:
        raise BrachiaError(f"unknown --reward {reward!r}; choices: {', '.join(R_POS_VARIANTS)}")
    from brachia_cli.engines.mixed import check_engine

    check_engine(engine)


def _report(summary: dict) -> None:
    # under torchrun every rank returns here; rank 0 speaks, the others only exit alike
    say = console if summary.get("rank", 0) == 0 else Console(quiet=True)
    done, total = summary["completed_iterations"], summary["total_iterations"]
    run = Path(summary["run_dir"])
    if summary.get("finished_before"):
        if summary.get("recipe_done"):
            say.print(f"{run} is finished: its recipe's last stage ended at iteration "
                      f"{done - 1}", soft_wrap=True, highlight=False)
            return
        say.print(f"{run} is finished: {done}/{total} iterations; to train on, give "
                  f"[bold]--iterations[/] more than {done}", soft_wrap=True, highlight=False)
        return
    if summary["checkpoint"] is None:
        say.print(f"interrupted before the first iteration: nothing saved; start again "
                  f"with another --run-name or delete {run}", soft_wrap=True, highlight=False)
        raise SystemExit(130)
    state = "interrupted, saved" if summary["interrupted"] else "finished"
    where = f" ({summary['stage']})" if summary.get("stage") else ""
    say.print(
        f"{state}: {done}/{total} iterations{where}; checkpoint {summary['checkpoint']}; "
        f"resume with [bold]brachia train --resume {run.name}[/]", soft_wrap=True
    )
    from brachia_cli.train import learning

    moved = learning.learning(run)
    if moved is not None:
        for line in learning.describe(moved):
            say.print(line, highlight=False, markup=False)
    best = summary.get("best")
    if best:
        say.print(f"best from the hardware start: iteration {best['iteration']}, "
                  f"{best['bars_reached_mean']:.2f} bars per trial on {best['course']} "
                  f"({run / 'checkpoints' / 'best.pt'})", soft_wrap=True, highlight=False)
    if summary["interrupted"]:
        raise SystemExit(130)


def _resolve_init_from(init_from: str | None, runs_dir: str, init_optimizer: bool = False,
                       reset_std: bool = False) -> str | None:
    """--init-from RUN as the checkpoint's path, or a one-line error naming RUN."""
    for flag, given in (("--init-optimizer", init_optimizer), ("--reset-std", reset_std)):
        if given and not init_from:
            raise BrachiaError(f"{flag} applies to a fine-tune: give --init-from RUN")
    from brachia_cli.policy import runs

    if not init_from:
        return None
    try:
        path = runs.resolve_checkpoint(init_from, runs_dir).absolute()
    except BrachiaError as exc:
        raise BrachiaError(f"--init-from {init_from}: {exc}") from exc
    # saved relative to the working directory where it lies under it (the repository,
    # for the committed runs), so a clone elsewhere reads a path that exists there too
    try:
        return str(path.relative_to(Path.cwd().absolute()))
    except ValueError:
        return str(path)


def _ppo_config(ppo, init_std: float | None, entropy_coef: float | None,
                learning_rate: float | None = None, lr_schedule: str | None = None,
                init_from: str | None = None, bound_loss: float | None = None,
                bound_margin: float | None = None):
    """``ppo`` with --init-std, --entropy-coef, --learning-rate, --lr-schedule,
    --bound-loss and --bound-margin applied where given. A fine-tune at a fixed rate must
    name the rate: the default (1e-3) is a fresh run's, a hundred times the rate a
    fine-tune's adaptive schedule sits at."""
    if lr_schedule == "fixed" and learning_rate is None and init_from:
        raise BrachiaError("--lr-schedule fixed with --init-from needs --learning-rate "
                           "(the default 1e-3 is a fresh run's; 1e-4 already lost a "
                           "fine-tune's start: lab/gap.md)")
    if init_std is not None:
        ppo = replace(ppo, init_std=init_std)
    if entropy_coef is not None:
        ppo = replace(ppo, entropy_coef=entropy_coef)
    if learning_rate is not None:
        ppo = replace(ppo, learning_rate=learning_rate)
    if lr_schedule is not None:
        ppo = replace(ppo, schedule=lr_schedule)
    if bound_loss is not None:
        ppo = replace(ppo, bound_coef=bound_loss)
    if bound_margin is not None:
        if not ppo.bound_coef:
            raise BrachiaError("--bound-margin needs --bound-loss")
        ppo = replace(ppo, bound_margin=bound_margin)
    return ppo


_LOG_EVERY = click.option(
    "--log-every", type=click.IntRange(1), default=10, show_default=True,
    help="when the output is not a terminal: a progress line every N iterations")
# options `train` and `ablate` share (an ablation's every run gets them)
_REWARD_CONFIG = click.option(
    "--reward-config", type=click.Path(dir_okay=False),
    help="reward YAML (default: the bundled Table III weights)")
_TASK_CONFIG = click.option(
    "--task-config", type=click.Path(dir_okay=False),
    help="task YAML (format: brachia-task): TaskConfig fields over the defaults, "
         "e.g. lab/configs/task_deadline.yaml")
_INIT_FROM = click.option(
    "--init-from", "init_from", default=None, metavar="RUN",
    help="fine-tune: start from RUN's (run, name or checkpoint) networks and curriculum, "
         "with a fresh optimiser (unless --init-optimizer) and the noise capped at "
         "--init-std (set to it with --reset-std)")
_INIT_OPTIMIZER = click.option(
    "--init-optimizer", is_flag=True,
    help="with --init-from, also continue RUN's optimiser (Adam's moments, its learning "
         "rate) instead of a fresh one, whose first steps move every weight by the full "
         "learning rate")
_RESET_STD = click.option(
    "--reset-std", is_flag=True,
    help="with --init-from, set the action noise std to --init-std on every joint "
         "instead of capping it there")
_INIT_STD = click.option(
    "--init-std", type=click.FloatRange(min=0, min_open=True), default=None,
    help="initial action noise std (default 1.0); with --init-from, its cap")
_LEARNING_RATE = click.option(
    "--learning-rate", type=click.FloatRange(min=0, min_open=True), default=None,
    help="PPO's learning rate (default 1e-3): the start of the adaptive schedule, or the "
         "whole run's with --lr-schedule fixed")
_LR_SCHEDULE = click.option(
    "--lr-schedule", type=click.Choice(["adaptive", "fixed"]), default=None,
    help="adaptive (default: rsl-rl's KL-driven step, floored at 1e-5) or fixed at "
         "--learning-rate, with --init-optimizer too (the source's Adam moments, this "
         "run's rate)")
_ENTROPY_COEF = click.option(
    "--entropy-coef", type=click.FloatRange(min=0), default=None,
    help="PPO entropy bonus (default 0.01)")
_BOUND_LOSS = click.option(
    "--bound-loss", type=click.FloatRange(min=0), default=None,
    help="PPO's bound loss coefficient: mean actions whose PD target lies past a joint "
         "limit are pulled back to it (brachia_cli/train/bounds.py; default 0, off)")
_BOUND_MARGIN = click.option(
    "--bound-margin", type=click.FloatRange(min=0), default=None,
    help="with --bound-loss: the loss starts this many of the joint's noise stds past "
         "its limit (default 0: at the limit)")


def _task(task_config: str | None) -> TaskConfig:
    return load_task_config(task_config) if task_config else TaskConfig()


def _given(ctx: click.Context, name: str) -> bool:
    return ctx.get_parameter_source(name) not in (None, ParameterSource.DEFAULT)


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def _recipe_config(ctx: click.Context, recipe_arg: str, values: dict):
    """The TrainConfig of ``brachia train --recipe RECIPE``: the recipe's stages, the
    command's engine and number of envs where given (else the recipe's defaults), and
    ``--iterations`` as a cap on the whole run."""
    from brachia_cli.train.recipe import resolve_recipe
    from brachia_cli.train.run import PPOConfig, TrainConfig

    for name in RECIPE_SETS:
        if _given(ctx, name):
            raise BrachiaError(f"{_option(name)} with --recipe: each stage of the recipe sets "
                               "it (its task, rewards and PPO settings); write a recipe file "
                               "(docs/training.md, Recipes)")
    if _given(ctx, "quick"):
        raise BrachiaError("--quick with --recipe: give one of them")
    recipe = resolve_recipe(recipe_arg)
    engine, num_envs = (values[name] if _given(ctx, name)
                        else recipe.defaults.get(name, values[name])
                        for name in ("engine", "num_envs"))
    _check_choices(values["reward"], engine)
    ppo = _ppo_config(PPOConfig(), None, None, bound_loss=values["bound_loss"],
                      bound_margin=values["bound_margin"])
    seed = values["seed"]
    cfg = TrainConfig(
        recipe=recipe.to_dict(), ppo=ppo, reward=values["reward"], ablation=values["ablation"],
        engine=engine, num_envs=num_envs, iterations=values["iterations"], seed=seed,
        run_name=values["run_name"] or f"{recipe.name}-s{seed}", runs_dir=values["runs_dir"],
        symmetry=values["symmetry"], save_interval=values["save_interval"],
        threads=values["threads"], workers=values["workers"],
        device=values["device"] or "cpu", distributed=values["distributed"],
        eval_every=values["eval_every"], eval_course=values["eval_course"],
        eval_episodes=values["eval_episodes"], eval_seconds=values["eval_seconds"],
        branch_from=values["branch_from"])
    # the first stage's task and reward file at the top of the config, as the run has them
    return replace(cfg, task=recipe.stages[0].task), recipe


def _describe_recipe(recipe, cfg, chosen: bool) -> str:
    most = recipe.most_iterations
    length = f"{most} iterations" if cfg.iterations is None else \
        f"the first {min(cfg.iterations, most)} of its {most} iterations"
    why = "" if chosen else " (brachia train's default without --recipe; the paper's two " \
        "stages: --recipe paper)"
    return (f"recipe {recipe.name}{why}: {len(recipe.stages)} stages, {length}, "
            f"{cfg.engine}, {cfg.num_envs} envs, seed {cfg.seed}")


def _quick(ctx: click.Context) -> dict:
    """:data:`QUICK`'s values of the options not given on the command line."""
    return {name: value for name, value in QUICK.items()
            if ctx.get_parameter_source(name) in (None, ParameterSource.DEFAULT)}


@click.command("train")
@click.option("--recipe", "recipe", default=None, metavar="NAME|FILE",
              help="train a recipe's stages in one run: a bundled recipe (brachia info "
                   "recipes: default, paper) or a recipe file; without --recipe and without "
                   "a reward-file, task, length or PPO option, the default recipe runs")
@click.option("--branch-from", "branch_from", default=None, metavar="RUN",
              help="with --recipe: start where RUN (a recipe run with the same settings) "
                   "ended the first stages it shares with this recipe, from its checkpoint "
                   "there, and train the rest (docs/training.md, Recipes)")
@click.option("--reward", default="wgrl-d", show_default=True,
              help=f"r_pos variant: {', '.join(R_POS_VARIANTS)}")
@_REWARD_CONFIG
@_TASK_CONFIG
@click.option("--ablation", default=None,
              help="keep only these WGRL terms: '+'-joined subset of pos, prog, succ; or none")
@engine_option("pybullet", "physics engine plugin, or a mix of them: mujoco=3+pybullet=1 "
               "trains 3/4 of the envs in MuJoCo and 1/4 in PyBullet, one worker process "
               "each (docs/training.md)", mix=True)
@click.option("--num-envs", type=click.IntRange(1), default=64, show_default=True,
              help="envs per process: with --distributed, each rank (GPU) runs this many")
@click.option("--threads", type=click.IntRange(0), default=0, show_default=True,
              help="cores to use (physics threads or workers, and the PPO update); "
                   "0 = all this process may use")
@click.option("--device", default=None,
              help="torch device of the policy, the PPO update and a GPU engine: cpu, cuda, "
                   "cuda:1 (default cpu; on --resume the run's own); CPU engines (mujoco, "
                   "pybullet) step on the CPU whatever it is")
@click.option("--distributed", is_flag=True,
              help="one process per GPU, launched by torchrun --nproc_per_node=GPUS -m "
                   "brachia_cli.cli train --distributed --device cuda ...; each rank takes "
                   "cuda:LOCAL_RANK and seed+RANK; rank 0 writes the run (docs/multigpu.md)")
@click.option("--workers", type=click.IntRange(0), default=0, show_default=True,
              help="engine worker processes (PyBullet); 0 = one per core")
@click.option("--iterations", type=click.IntRange(1), default=None,
              help="total iterations (default: stage 1 + stage 2 = 4000 + 9000); with "
                   "--recipe, the run stops there (a --resume with more goes on)")
@click.option("--stage1-iterations", type=click.IntRange(0), default=None,
              help="iterations of stage 1 (default from the reward config: 4000)")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--run-name", default=None, help="run directory name under --runs-dir "
              "(default REWARD-sSEED)")
@click.option("--runs-dir", default=None,
              help="where runs are written (default: $BRACHIA_RUNS, else ./runs)")
@click.option("--resume", "resume", default=None, metavar="RUN",
              help="continue RUN (a run directory, or a name under --runs-dir) where it "
                   "stopped")
@click.option("--symmetry", is_flag=True, help="left/right mirror data augmentation")
@_INIT_FROM
@_INIT_OPTIMIZER
@_RESET_STD
@_INIT_STD
@_ENTROPY_COEF
@_LEARNING_RATE
@_LR_SCHEDULE
@click.option("--save-interval", type=click.IntRange(1), default=50, show_default=True)
@click.option("--threshold-start", type=click.FloatRange(0, 1, min_open=True), default=None,
              help="initial waypoint threshold (default 0.03, the paper's)")
@click.option("--eval-every", type=click.IntRange(0), default=0, show_default=True,
              help="every N iterations, evaluate the newest checkpoint from the hardware "
                   "start as brachia eval does, log it (start_eval in metrics.jsonl) and "
                   "keep the best as checkpoints/best.pt; 0 = off")
@click.option("--eval-course", default="flat400", show_default=True,
              help="with --eval-every: the course (a bundled name or a file)")
@click.option("--eval-episodes", type=click.IntRange(1), default=10, show_default=True,
              help="with --eval-every: trials per evaluation")
@click.option("--eval-seconds", type=click.FloatRange(min=0, min_open=True), default=30.0,
              show_default=True, help="with --eval-every: seconds per trial")
@_BOUND_LOSS
@_BOUND_MARGIN
@_LOG_EVERY
@click.option("--quick", is_flag=True,
              help="a quick start that shows learning: the first stage of the shipped "
                   "default's recipe at small scale (MuJoCo, 128 envs, 150 iterations, "
                   "8 s episodes, half the starts mid-reach, thresholds from 0.3; "
                   "brachia_cli/task/configs/quickstart_*.yaml), about 2 minutes on 2 "
                   "cores; run name quick-sSEED; an option given still applies")
@click.pass_context
def train(ctx, recipe, reward, reward_config, task_config, ablation, engine, num_envs,
          threads, device, distributed, workers, iterations, stage1_iterations, seed, run_name,
          runs_dir, resume, symmetry, save_interval, threshold_start, log_every, init_from,
          init_optimizer, reset_std, init_std, entropy_coef, learning_rate,
          lr_schedule, eval_every, eval_course, eval_episodes, eval_seconds,
          bound_loss, bound_margin, quick, branch_from) -> None:
    """Train a brachiation policy: a recipe's stages (`--recipe`; `brachia info recipes`),
    or WGRL stage 1 then stage 2 (paper Sec. III-E) over the options' reward and task.
    Without --recipe and without a reward-file, task, length or PPO option, the `default`
    recipe runs (what made the shipped policy, then the paper's stage 2). `--quick` is a
    two-minute start that shows the waypoint pass rates rising.

    The cores are shared between the physics and the PPO update by brachia itself
    (`--threads`, `--workers`; no OMP_NUM_THREADS needed). A run is written to
    RUNS_DIR/RUN_NAME (see brachia_cli/policy/runs.py for the layout)."""
    from brachia_cli.policy import runs
    from brachia_cli.train.run import PPOConfig, TrainConfig
    from brachia_cli.train.run import train as run_training

    runs_dir = str(runs.default_runs_dir(runs_dir))
    if quick and resume:
        raise BrachiaError("--quick starts a new run; --resume continues RUN with its own "
                           "settings: give one of them")
    if recipe and resume:
        raise BrachiaError("--recipe starts a new run; --resume continues RUN with its own "
                           "recipe: give one of them")
    if branch_from and not recipe:
        raise BrachiaError("--branch-from starts a recipe's later stages from another run: "
                           "give --recipe too")
    chosen = recipe is not None
    if not quick and not resume and not chosen \
            and not any(_given(ctx, name) for name in ONE_CONFIG_OPTIONS):
        recipe = DEFAULT_RECIPE
    if recipe:
        cfg, resolved = _recipe_config(ctx, recipe, {
            "reward": reward, "ablation": ablation, "engine": engine, "num_envs": num_envs,
            "iterations": iterations, "seed": seed, "run_name": run_name,
            "runs_dir": runs_dir, "symmetry": symmetry, "save_interval": save_interval,
            "threads": threads, "workers": workers, "device": device,
            "distributed": distributed, "eval_every": eval_every, "eval_course": eval_course,
            "eval_episodes": eval_episodes, "eval_seconds": eval_seconds,
            "bound_loss": bound_loss, "bound_margin": bound_margin,
            "branch_from": branch_from})
        if branch_from:  # said before anything else: a branch that cannot go on
            from brachia_cli.train.run import branch_point, stage_plan

            branch_point(cfg, stage_plan(cfg)[0])
        if not distributed or os.environ.get("RANK", "0") == "0":
            console.print(_describe_recipe(resolved, cfg, chosen), highlight=False,
                          soft_wrap=True)
        _report(run_training(cfg, console=console, log_every=log_every))
        return
    if quick:
        preset = _quick(ctx)
        engine = preset.get("engine", engine)
        num_envs = preset.get("num_envs", num_envs)
        iterations = preset.get("iterations", iterations)
        task_config = preset.get("task_config", task_config)
        reward_config = preset.get("reward_config", reward_config)
        run_name = run_name or f"quick-s{seed}"
        console.print(f"quick start: the recipe's first stage, {engine}, {num_envs} envs, "
                      f"{iterations} iterations; the pass rates w1-w3 rise",
                      highlight=False, soft_wrap=True)
    if resume:
        run = Path(resume) if Path(resume).is_dir() else Path(runs_dir) / resume
        if runs.is_read_only(run):
            raise BrachiaError(f"--resume {resume}: {run} is committed with brachia and not "
                               "trained on; copy it under runs/ first")
        runs_dir, resume = str(run.parent), run.name
        config_file = run / runs.CONFIG_FILE
        if not config_file.exists():
            raise BrachiaError(f"--resume {resume}: no run at {config_file.parent}")
        try:
            data = yaml.safe_load(config_file.read_text())
            cfg = TrainConfig.from_dict({k: v for k, v in data.items() if k != "resolved"})
        except (yaml.YAMLError, TypeError) as exc:
            raise BrachiaError(f"{config_file}: not a brachia training config: {exc}") from exc
        # how it runs is this command's: --distributed, and --device if given
        cfg = replace(cfg, runs_dir=runs_dir, device=device or cfg.device,
                      distributed=distributed)
        if iterations is not None:
            cfg = replace(cfg, iterations=iterations)
        _report(run_training(cfg, resume=True, console=console, log_every=log_every))
        return
    _check_choices(reward, engine)
    task = _task(task_config)
    if threshold_start is not None:
        task = replace(task, waypoints=replace(task.waypoints, threshold_start=threshold_start))
    init_from = _resolve_init_from(init_from, runs_dir, init_optimizer, reset_std)
    ppo = _ppo_config(PPOConfig(), init_std, entropy_coef, learning_rate, lr_schedule,
                      init_from, bound_loss, bound_margin)
    cfg = TrainConfig(
        task=task, ppo=ppo, init_from=init_from, init_optimizer=init_optimizer,
        reset_std=reset_std,
        reward=reward, reward_config=reward_config, ablation=ablation, engine=engine,
        num_envs=num_envs, iterations=iterations, stage1_iterations=stage1_iterations,
        seed=seed, run_name=run_name or f"{reward}-s{seed}", runs_dir=runs_dir,
        symmetry=symmetry, save_interval=save_interval, threads=threads, workers=workers,
        device=device or "cpu", distributed=distributed, eval_every=eval_every,
        eval_course=eval_course, eval_episodes=eval_episodes, eval_seconds=eval_seconds,
    )
    _report(run_training(cfg, console=console, log_every=log_every))


ABLATIONS = {
    "rpos": [{"reward": v} for v in R_POS_VARIANTS],
    "wgrl-terms": [
        {"ablation": "+".join(c) if c else "none"}
        for k in (3, 2, 1, 0) for c in itertools.combinations(("pos", "prog", "succ"), k)
    ],
    # issue 14's curves: the full WGRL-d, without r_prog, without r_succ
    "prog-succ": [{"ablation": a} for a in ("pos+prog+succ", "pos+succ", "pos+prog")],
}


@click.command("ablate")
@click.argument("study", type=click.Choice(sorted(ABLATIONS)))
@click.option("--seeds", type=click.IntRange(1), default=3, show_default=True)
@click.option("--iterations", type=click.IntRange(1), default=8000, show_default=True)
@click.option("--num-envs", type=click.IntRange(1), default=64, show_default=True)
@engine_option("pybullet", "physics engine plugin, or a mix of them: mujoco=3+pybullet=1 "
               "trains 3/4 of the envs in MuJoCo and 1/4 in PyBullet, one worker process "
               "each (docs/training.md)", mix=True)
@click.option("--runs-dir", default=None,
              help="where runs are written (default: $BRACHIA_RUNS, else ./runs)")
@_REWARD_CONFIG
@_TASK_CONFIG
@_INIT_FROM
@_INIT_OPTIMIZER
@_RESET_STD
@_INIT_STD
@_ENTROPY_COEF
@_LEARNING_RATE
@_LR_SCHEDULE
@_BOUND_LOSS
@_BOUND_MARGIN
@_LOG_EVERY
def ablate(study, seeds, iterations, num_envs, engine, runs_dir, reward_config, task_config,
           init_from, init_optimizer, reset_std, init_std, entropy_coef, learning_rate,
           lr_schedule, bound_loss, bound_margin, log_every) -> None:
    """The paper's ablations, one command each, over seeds: `rpos` (the four r_pos
    variants), `wgrl-terms` (the eight on/off combinations of r_pos, r_prog, r_succ) or
    `prog-succ` (WGRL-d whole, without r_prog, without r_succ). Every run gets the same
    reward and task files and, with --init-from, the same starting networks. Then draw
    them with `brachia plot curves`."""
    from brachia_cli.policy import runs
    from brachia_cli.train.run import PPOConfig, TrainConfig
    from brachia_cli.train.run import train as run_training

    runs_dir = str(runs.default_runs_dir(runs_dir))
    _check_choices("wgrl-d", engine)
    task = _task(task_config)
    init_from = _resolve_init_from(init_from, runs_dir, init_optimizer, reset_std)
    ppo = _ppo_config(PPOConfig(), init_std, entropy_coef, learning_rate, lr_schedule,
                      init_from, bound_loss, bound_margin)
    names = []
    for variant in ABLATIONS[study]:
        for seed in range(seeds):
            label = variant.get("reward") or variant["ablation"]
            name = f"ablate-{study}-{label}-s{seed}"
            cfg = TrainConfig(engine=engine, num_envs=num_envs, iterations=iterations,
                              seed=seed, run_name=name, runs_dir=runs_dir, task=task,
                              ppo=ppo, init_from=init_from, init_optimizer=init_optimizer,
                              reset_std=reset_std,
                              reward_config=reward_config,
                              **variant)
            console.print(f"[bold]{name}[/]")
            _report(run_training(cfg, console=console, log_every=log_every))
            names.append(name)
    console.print(
        "draw: brachia plot curves "
        + " ".join(str(Path(runs_dir) / n) for n in names)
        + f" -o {study}.png"
    )
