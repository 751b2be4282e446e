"""``brachia info``: what the robot, courses and installed plugins are."""

from __future__ import annotations

import click
from rich.console import Console
from rich.table import Table

from brachia_cli import DEFAULT_ROBOT, plugins

console = Console()


@click.group("info")
def info() -> None:
    """Show the robot model, the named courses, the training recipes or the installed
    plugins."""


@info.command("robot")
@click.option("--robot", "robot_path", default=str(DEFAULT_ROBOT), show_default=True,
              help="robot.yaml to read")
def info_robot(robot_path: str) -> None:
    """Joints (SPEC order), limits, gains, actuators and link masses."""
    from brachia_cli.robot.kinematics import link_frames
    from brachia_cli.robot.model import load_robot

    robot = load_robot(robot_path)
    # two tables, so that each fits an 80-column terminal
    joints = Table(title=f"{robot.name}: joints (action/observation order)")
    gains = Table(title="PD gains, default pose and CAN address")
    for col in ("#", "joint", "motor", "lower\nrad", "upper\nrad", "torque\nN·m",
                "vel\nrad/s", "rotor\ng·m²"):
        joints.add_column(col, justify="left" if col in ("joint", "motor") else "right")
    for col in ("#", "joint", "kp", "kd", "default\nrad", "CAN"):
        gains.add_column(col, justify="left" if col == "joint" else "right")
    for i, (j, q0) in enumerate(zip(robot.joints, robot.default_pose, strict=True)):
        joints.add_row(str(i), j.name, j.actuator.name, f"{j.lower:+.2f}", f"{j.upper:+.2f}",
                       f"{robot.torque_limit[i]:g}", f"{robot.velocity_limit[i]:g}",
                       f"{j.actuator.armature * 1e3:.2f}")
        gains.add_row(str(i), j.name, f"{j.kp:g}", f"{j.kd:g}", f"{q0:+.3f}",
                      f"{j.port}:{j.can_id}")
    console.print(joints)
    console.print(gains)
    links = Table(title="links")
    for col in ("link", "mass kg", "com (m)", "collision shapes"):
        links.add_column(col)
    for link in robot.links:
        links.add_row(link.name, f"{link.mass:.3f}", " ".join(f"{c:+.3f}" for c in link.com),
                      ", ".join(sorted({c.kind for c in link.collisions})) or "-")
    console.print(links)
    frames = link_frames(robot, robot.default_pose)
    hook_top = max(
        (frames[h.link] @ [h.arc_centre[0], 0, h.arc_centre[2], 1])[2]
        + h.inner_radius + 0.016 for h in robot.hooks
    )
    torso = robot.link(robot.torso_link)
    bottom = -0.5 * max(c.size[2] for c in torso.collisions if c.kind == "box")
    console.print(
        f"total mass [bold]{robot.total_mass:.2f} kg[/] (torso {robot.torso_mass:.2f} kg); "
        f"height in the hanging pose {hook_top - bottom:.3f} m; hooks: "
        f"{2 * robot.hooks[0].inner_radius * 1000:.0f} mm inner diameter, "
        f"{len(robot.hooks[0].collisions)} capsules each; e_ref {robot.energy_reference:g} J"
    )


@info.command("courses")
def info_courses() -> None:
    """Named courses and course generators."""
    from brachia_cli.course.resolve import named_courses, resolve_course

    table = Table(title="named courses (--course NAME; a path works too)")
    for col in ("name", "bars", "description"):
        table.add_column(col)
    for name in named_courses():
        course = resolve_course(name)
        table.add_row(name, str(len(course.bars)), course.description)
    console.print(table)
    console.print("generators: " + ", ".join(plugins.available("courses")))


@info.command("recipes")
def info_recipes() -> None:
    """The bundled training recipes (brachia train --recipe NAME): each stage's length
    (iterations), task and reward files, the reward column it trains and what it carries
    from the stage before; under it, the stages that keep their best checkpoint."""
    from pathlib import Path

    from brachia_cli.train.recipe import CARRY, RECIPES_DIR, bundled_recipes, resolve_recipe

    for name in bundled_recipes():
        recipe = resolve_recipe(name)
        most = recipe.most_iterations
        defaults = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in recipe.defaults.items())
        kept = [f"stage {k} ({s.name}) keeps its best checkpoint: {s.keep_best['episodes']} "
                f"x {s.keep_best['seconds']:g} s on {s.keep_best['course']} every "
                f"{s.keep_best['every']} iterations"
                + (f", in {' and '.join(s.keep_best['engines'])} (the worse counts)"
                   if s.keep_best.get("engines") else "")
                for k, s in enumerate(recipe.stages, start=1) if s.keep_best]
        table = Table(title=f"{name}: {len(recipe.stages)} stages, {most} iterations"
                      + (f" ({defaults} unless given)" if defaults else ""),
                      caption="\n".join([recipe.description, *kept]),
                      caption_justify="left")
        for col in ("#", "stage", "length", "task", "rewards", "col", "carried"):
            table.add_column(col, justify="right" if col in ("#", "length", "col")
                             else "left", no_wrap=col in ("stage", "task", "rewards"))
        for k, stage in enumerate(recipe.stages, start=1):
            left = [c for c in CARRY if c not in stage.carry]
            carried = ("-" if not stage.carry else "all" if not left
                       else ", ".join(stage.carry) if len(left) > 1 else f"no {left[0]}")
            table.add_row(str(k), stage.name, stage.length_text(),
                          Path(stage.task_file).stem if stage.task_file else "defaults",
                          Path(stage.rewards_file or "wgrl").stem, str(stage.reward_stage),
                          carried)
        console.print(table)
    console.print(f"files: {RECIPES_DIR}; a recipe file of your own: brachia train --recipe "
                  "FILE (docs/training.md, Recipes)", highlight=False, soft_wrap=True)


@info.command("plugins")
def info_plugins() -> None:
    """Every entry-point plugin group and what is installed in it."""
    from importlib.metadata import entry_points

    table = Table(title="plugins (entry points)")
    for col in ("group", "name", "target"):
        table.add_column(col)
    for kind, group in plugins.GROUPS.items():
        eps = sorted(entry_points(group=group), key=lambda ep: ep.name)
        if not eps:
            table.add_row(group, "-", f"(no {kind} installed)")
        for ep in eps:
            table.add_row(group, ep.name, ep.value)
    console.print(table)
