"""``snakewarp``: evolve, resume, replay, show, experiment and report from the command line."""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Evolve Snakebot gaits with grammar-guided GP and learned mutation "
                       "strategies (LPCSG), physics in NVIDIA Warp.")


def _fail(message: str) -> None:
    typer.secho(f"error: {message}", err=True, fg="red")
    raise typer.Exit(2)


#: help of ``--set``, an option of evolve, experiment and replay
SET_HELP = ("FIELD=VALUE: any config field by its dotted path, the value read as YAML (e.g. "
            "snake.rolling_resistance_m=0.0001); repeatable")


def _user_errors():
    """The exceptions that mean bad input or a bad run directory, reported without traceback."""
    import lpcsg
    from snakewarp.config import ConfigError
    from snakewarp.rundir import RunDirError

    return (lpcsg.GrammarError, lpcsg.TreeError, ConfigError, RunDirError, ValueError,
            FileNotFoundError, MemoryError)


def _write_failure(e: OSError) -> str:
    return (f"cannot write {e.filename or 'the run directory'} ({e.strerror or e}); "
            "the last checkpoint is intact")


def _run_with_progress(runs, plain: Optional[bool] = None) -> bool:
    """Advance runs to the end with a progress display; False if stopped by Ctrl-C."""
    import warp as wp

    from cli.progress import GenerationProgress
    from snakewarp.runner import run_until_done

    wp.init()  # before the live display, so Warp's start-up warnings do not tear it
    try:
        with GenerationProgress(plain=plain) as progress:
            run_until_done(runs, on_generation=progress)
    except KeyboardInterrupt:
        typer.secho("interrupted: the last finished generation is saved; continue with "
                    f"`snakewarp resume {runs[0].path}`", err=True, fg="yellow")
        return False
    except OSError as e:
        _fail(f"{_write_failure(e)}; continue with `snakewarp resume {runs[0].path}` once "
              "it is fixed")
    except MemoryError as e:
        _fail(str(e))
    finally:
        for r in runs:
            r.rundir.close()
    return True


def _finish(run, replay: bool) -> None:
    typer.echo(f"best-of-run fitness {run.best_fitness:.3f} after generation "
               f"{run.history[-1]['generation']}  ->  {run.path / 'best.xml'}")
    if replay:
        from snakewarp.replay import replay_run

        out = replay_run(run.path)
        typer.echo(f"replay written to {out}")


def _resampling(on: bool) -> dict:
    """Config overrides of --fitness-resample: fresh perturbations need every genotype
    re-evaluated each generation, so the fitness cache goes off with it."""
    return {"fitness_resample": True, "gp.cache_fitness": False} if on else {}


def _int_list(text: str, option: str) -> list[int]:
    """The comma-separated integers of ``option``'s value, or a ValueError naming it."""
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"{option}: expected comma-separated integers, got {text!r}") from None


@app.command()
def evolve(
    grammar: Path = typer.Option(Path("grammars/snake.bnf"), help="BNF grammar file"),
    variant: Optional[str] = typer.Option(None, help="lms (default) or canonical"),
    fitness: Optional[str] = typer.Option(None, help="any (default), forward or tunnel"),
    scene: Optional[str] = typer.Option(
        None, help="flat (default), tunnel, challenging, pile, pen, or a scene file (YAML: "
                   "boxes: [{min: [x, y, z], max: [x, y, z]}, ...] in m)"),
    scene_seed: Optional[int] = typer.Option(None, help="seed of random scene geometry"),
    damage: Optional[int] = typer.Option(None, help="number of dead joints, evenly spread"),
    fitness_replicas: Optional[int] = typer.Option(
        None, help="trials per genotype, perturbed by 1 mrad; fitness is their mean (1)"),
    fitness_resample: bool = typer.Option(
        False, help="new perturbations every generation (re-evaluates the whole population)"),
    population: Optional[int] = typer.Option(None, help="population size (200)"),
    generations: Optional[int] = typer.Option(None, help="max generations (40)"),
    target: Optional[float] = typer.Option(None, help="stop when best fitness exceeds (100)"),
    steps: Optional[int] = typer.Option(None, help="control steps per trial (180)"),
    seed: Optional[int] = typer.Option(None, help="random seed (0)"),
    device: Optional[str] = typer.Option(
        None, help="cpu (default, all cores), cuda:N, or cuda:N+cpu (GPU and host cores)"),
    config: Optional[Path] = typer.Option(None, help="YAML file with EvolveConfig fields"),
    set_: Optional[list[str]] = typer.Option(None, "--set", help=SET_HELP),
    out: Optional[Path] = typer.Option(None, help="run directory (default runs/evolve-...)"),
    replay: bool = typer.Option(True, help="write replay images of the best gait at the end"),
    plain: Optional[bool] = typer.Option(None, help="plain progress lines (default: if no tty)"),
) -> None:
    """Run one evolution with the paper's defaults (Table 1), checkpointing every generation."""
    try:
        from snakewarp.config import EvolveConfig, load_config, merge, parse_sets, scene_overrides
        from snakewarp.physics import check_device
        from snakewarp.runner import start_run

        cfg = load_config(config) if config else EvolveConfig()
        cfg = merge(cfg, {"gp.variant": variant, "fitness": fitness, **scene_overrides(scene),
                          "scene_seed": scene_seed, "damage": damage,
                          "fitness_replicas": fitness_replicas,
                          **_resampling(fitness_resample),
                          "gp.population_size": population, "gp.max_generations": generations,
                          "gp.target_fitness": target, "snake.n_steps": steps, "seed": seed,
                          "device": device, **parse_sets(set_)})
        check_device(cfg.device)
        try:
            grammar_text = grammar.read_text()
        except OSError as e:
            _fail(f"{grammar}: cannot read grammar ({e.strerror})")
        if out is None:
            stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
            out = Path("runs") / f"evolve-{stamp}-{cfg.gp.variant}-s{cfg.seed}"
        run = start_run(out, cfg, grammar_text)
    except _user_errors() as e:
        _fail(str(e))
    except OSError as e:
        _fail(f"cannot write {e.filename or out} ({e.strerror or e})")
    typer.echo(f"run directory {run.path}")
    if _run_with_progress([run], plain):
        _finish(run, replay)
    else:
        raise typer.Exit(130)


@app.command()
def resume(
    run_dir: Path = typer.Argument(..., help="run directory written by `snakewarp evolve`"),
    replay: bool = typer.Option(True, help="write replay images of the best gait at the end"),
    plain: Optional[bool] = typer.Option(None, help="plain progress lines (default: if no tty)"),
) -> None:
    """Continue a run from its last checkpoint (same result as an uninterrupted run on CPU)."""
    try:
        from snakewarp.physics import check_device
        from snakewarp.runner import resume_run

        run = resume_run(run_dir)
        check_device(run.cfg.device)
    except _user_errors() as e:
        _fail(str(e))
    except OSError as e:
        _fail(_write_failure(e))
    if run.finished:
        run.rundir.close()
        typer.echo(f"{run_dir}: already finished")
        _finish(run, False)
        return
    if _run_with_progress([run], plain):
        _finish(run, replay)
    else:
        raise typer.Exit(130)


@app.command("replay")
def replay_cmd(
    source: Path = typer.Argument(..., help="run directory or genotype XML file"),
    scene: Optional[str] = typer.Option(None, help="replay in another scene (a name or a "
                                                   "scene file)"),
    damage: Optional[int] = typer.Option(None, help="replay with N dead joints"),
    grammar: Path = typer.Option(Path("grammars/snake.bnf"), help="grammar of an XML genotype"),
    out: Optional[Path] = typer.Option(None, help="output folder (RUN_DIR/replay or ./replay)"),
    usd: bool = typer.Option(False, help="also write a USD stage (needs usd-core)"),
    gif: bool = typer.Option(True, help="write the animated GIF"),
    mujoco: bool = typer.Option(False, help="also run the table in MuJoCo (0.1 ms; needs the "
                                            "mujoco extra) and report its fitness beside"),
    set_: Optional[list[str]] = typer.Option(None, "--set", help=SET_HELP),
) -> None:
    """Re-simulate a gait: top/side views, Figure 10 trajectory, GIF, fitness as text."""
    try:
        from snakewarp.config import parse_sets
        from snakewarp.replay import load_genotype, replay

        g = load_genotype(source, grammar)
        target = out or (source / "replay" if source.is_dir() else Path("replay") / source.stem)
        summary = replay(g, target, scene=scene, damage=damage, usd=usd, gif=gif,
                         overrides=parse_sets(set_), mujoco=mujoco)
    except (*_user_errors(), ImportError) as e:
        _fail(str(e))
    typer.echo((target / "fitness.txt").read_text().rstrip())
    for name, path in summary["files"].items():
        typer.echo(f"{name:16s} {path}")


@app.command()
def show(
    source: Path = typer.Argument(..., help="run directory or genotype XML file"),
    grammar: Path = typer.Option(Path("grammars/snake.bnf"), help="grammar of an XML genotype"),
) -> None:
    """Print the best genotype as readable formulas for both actuators."""
    try:
        from lpcsg.expr import Expression
        from lpcsg import phenotype
        from snakewarp.replay import load_genotype

        g = load_genotype(source, grammar)
        h, v = (Expression.parse(p.strip()) for p in phenotype(g.tree).split(";"))
    except _user_errors() as e:
        _fail(str(e))
    if g.recorded_fitness is not None:
        typer.echo(f"fitness     {g.recorded_fitness:.3f}")
    typer.echo(f"horizontal  {h.to_infix()}")
    typer.echo(f"vertical    {v.to_infix()}")


@app.command()
def experiment(
    name: str = typer.Argument(..., help="preset: fig5-any, fig6-forward, fig7-tunnel, "
                                         "fig8-challenging, fig11-13-generality, "
                                         "fig14-damage"),
    runs: int = typer.Option(10, help="independent runs of each variant"),
    grammar: Path = typer.Option(Path("grammars/snake.bnf"), help="BNF grammar file"),
    from_dir: Optional[Path] = typer.Option(None, "--from",
                                            help="experiment whose best-of-run gaits to adapt"),
    variants: str = typer.Option("lms,canonical", help="comma-separated variants"),
    fitness_replicas: Optional[int] = typer.Option(
        None, help="trials per genotype, perturbed by 1 mrad; fitness is their mean (1)"),
    fitness_resample: bool = typer.Option(
        False, help="new perturbations every generation (re-evaluates the whole population)"),
    population: Optional[int] = typer.Option(None, help="population size (200)"),
    generations: Optional[int] = typer.Option(None, help="max generations (40)"),
    target: Optional[float] = typer.Option(None, help="success threshold (100)"),
    steps: Optional[int] = typer.Option(None, help="control steps per trial (180)"),
    seed: Optional[int] = typer.Option(None, help="seed of run 0; run k uses seed + k"),
    device: Optional[str] = typer.Option(None, help="cpu (default), cuda:N or cuda:N+cpu"),
    devices: Optional[str] = typer.Option(
        None, help="local backend: deal runs over these devices, one worker each "
                   "(cuda:0,cuda:1,...; cpu may repeat)"),
    config: Optional[Path] = typer.Option(None, help="YAML file with EvolveConfig fields"),
    set_: Optional[list[str]] = typer.Option(None, "--set", help=SET_HELP),
    out: Optional[Path] = typer.Option(None, help="experiment directory (runs/<name>)"),
    resume: bool = typer.Option(False, help="continue an interrupted experiment"),
    backend: str = typer.Option("local", help="local (this machine, batched) or ray"),
    processes: Optional[int] = typer.Option(
        None, help="local backend: host processes that share the runs' GP work (default: on "
                   "a GPU one per run up to the cores but one; on the CPU 1)"),
    ray_address: Optional[str] = typer.Option(None, help="existing Ray cluster to join"),
    batch: int = typer.Option(1, help="runs per Ray task"),
    report: bool = typer.Option(True, help="write the report when all runs are done"),
    plain: Optional[bool] = typer.Option(None, help="plain progress lines (default: if no tty)"),
) -> None:
    """Run one of the paper's Section 4 experiments: R runs of LMS and of canonical GP."""
    try:
        from snakewarp.config import EvolveConfig, load_config, parse_sets
        from snakewarp.experiment import plan_experiment, preset

        if name == "fig11-13-generality":
            if from_dir is None:
                raise ValueError("fig11-13-generality evaluates an adaptation: give --from "
                                 "a finished fig8-challenging experiment")
            from snakewarp.generality import evaluate_generality

            target = out or Path("runs") / name
            evaluate_generality(from_dir, target)
            typer.echo(f"report written to {target / 'report.md'}")
            return
        preset(name)
        if backend not in ("local", "ray"):
            raise ValueError(f"unknown backend {backend!r}; valid: local, ray")
        if processes is not None and processes < 1:
            raise ValueError(f"--processes must be at least 1, got {processes}")
        base = load_config(config) if config else EvolveConfig()
        overrides = {"gp.population_size": population, "gp.max_generations": generations,
                     "gp.target_fitness": target, "snake.n_steps": steps, "seed": seed,
                     "device": device, "fitness_replicas": fitness_replicas,
                     **_resampling(fitness_resample), **parse_sets(set_)}
        if backend == "local":  # a Ray cluster's devices are its workers' to check
            from snakewarp.physics import check_device

            for d in sorted(set(devices.split(",") if devices else [device or base.device])):
                check_device(d.strip())
        try:
            grammar_text = grammar.read_text()
        except OSError as e:
            _fail(f"{grammar}: cannot read grammar ({e.strerror})")
        out = out or Path("runs") / name
        specs = plan_experiment(name, out, grammar_text, runs, base, overrides, from_dir,
                                resume, tuple(v.strip() for v in variants.split(",")))
        if devices:
            from snakewarp.experiment import spread

            specs = spread(specs, [d.strip() for d in devices.split(",")])
    except _user_errors() as e:
        _fail(str(e))
    except OSError as e:
        _fail(f"cannot write {e.filename or out} ({e.strerror or e})")
    typer.echo(f"experiment {name}: {len(specs)} runs in {out}")
    try:
        if backend == "ray":
            from snakewarp.distributed import run_ray

            run_ray(specs, ray_address, batch, on_done=lambda p, b: typer.echo(
                f"{p}: best {b:.3f}", err=True))
        else:
            import warp as wp

            from cli.progress import GenerationProgress
            from snakewarp.experiment import run_local

            wp.init()  # before the live display, so Warp's start-up warnings do not tear it
            with GenerationProgress(plain=plain) as progress:
                run_local(specs, on_generation=progress, processes=processes)
    except KeyboardInterrupt:
        typer.secho(f"interrupted: continue with `snakewarp experiment {name} --out {out} "
                    "--resume`", err=True, fg="yellow")
        raise typer.Exit(130)
    except OSError as e:
        _fail(f"{_write_failure(e)}; continue with `snakewarp experiment {name} --out {out} "
              "--resume` once it is fixed")
    except MemoryError as e:
        _fail(str(e))
    except _user_errors() as e:
        _fail(str(e))
    if report:
        from snakewarp.report import write_report

        typer.echo(f"report written to {write_report(out)}")


@app.command("report")
def report_cmd(
    exp_dir: Path = typer.Argument(..., help="experiment directory"),
    fmt: str = typer.Option("md", "--format", help="md or html"),
    out: Optional[Path] = typer.Option(None, help="output folder (EXP_DIR/report)"),
    mujoco: bool = typer.Option(False, help="also run every best-of-run gait in MuJoCo (needs "
                                            "the mujoco extra) and tabulate its fitness there"),
    mujoco_copies: int = typer.Option(
        1, min=1, max=64, help="also compare N-copy ensembles in both engines (implies --mujoco; "
                               "the table perturbed by the run's fitness noise; N trials a gait "
                               "in each, ~3 s each in MuJoCo)"),
    substeps: Optional[str] = typer.Option(
        None, help="also run every best-of-run gait at these physics substeps per control step "
                   "(comma-separated, e.g. 80,320) and tabulate its fitness there"),
    device: Optional[str] = typer.Option(None, help="device of those re-runs (each run's own, "
                                                    "or cpu where this machine lacks it)"),
) -> None:
    """Write the experiment's report: the paper's panels, a table beside the paper's values, CSV."""
    from snakewarp.report import write_report

    try:
        counts = _int_list(substeps, "--substeps") if substeps else ()
        if device:
            from snakewarp.physics import check_device

            check_device(device)
        path = write_report(exp_dir, out, fmt, mujoco=mujoco or mujoco_copies > 1,
                            mujoco_copies=mujoco_copies,
                            substeps=counts, device=device)
        typer.echo(f"report written to {path}")
    except (*_user_errors(), ImportError) as e:
        _fail(str(e))


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
