"""`workbench` command line: run · geometry · compare · watch · gui · study · validate · lab · propose · optimise.

Exit codes: 0 done; 2 a user mistake (a bad design or study file, a bad option, an --out folder that cannot
be written, a full disk), one clear message; 3 a simulation failure; 130 interrupted (Ctrl-C), one line.
`--debug` shows the traceback instead of the message.
"""
from __future__ import annotations

import errno
import functools
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any, Callable, List, Optional

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")


def _interrupted_while_starting(signum: int, frame: Any) -> None:
    sys.stderr.write("interrupted\n")
    os._exit(130)


# Ctrl-C while the command line itself is being imported (typer, rich): one line and exit code 130, no
# traceback. The handler is put back at the end of this module, so importing it elsewhere changes nothing.
_CATCH_START = (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler)
if _CATCH_START:
    signal.signal(signal.SIGINT, _interrupted_while_starting)

import typer  # noqa: E402

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="DEM design workbench for seed meters: design -> simulate -> metrics, videos, studies.")
STATE = {"debug": False, "invoked": False}


class _CommandInterrupted(Exception):
    """Ctrl-C inside a command (start-up, Taichi compilation, ...): typer would turn KeyboardInterrupt into a
    silent exit; this one reaches `main`, which prints one line and returns 130."""


def _interruptible(command: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        STATE["invoked"] = True
        try:
            return command(*args, **kwargs)
        except KeyboardInterrupt:
            raise _CommandInterrupted() from None

    return wrapper


SetOption = typer.Option(None, "--set", "-s", help="override a design key: part.parameters.wheel_diameter=70mm")
OutOption = typer.Option(Path("runs"), "--out", "-o", help="folder for run folders")
QuietOption = typer.Option(False, "--quiet", "-q", help="no progress bars or tables (for scripts)")


@app.callback()
def main_options(debug: bool = typer.Option(False, "--debug", help="show tracebacks")) -> None:
    STATE["debug"] = debug


@app.command()
@_interruptible
def run(
    design: Optional[Path] = typer.Argument(None, help="design YAML file (optional with --resume)"),
    set_: Optional[List[str]] = SetOption,
    out: Path = OutOption,
    no_video: bool = typer.Option(False, "--no-video", help="skip the video"),
    force: bool = typer.Option(False, "--force", help="rerun even if an identical run has finished"),
    resume: Optional[Path] = typer.Option(None, "--resume", help="continue the run folder from its checkpoint"),
    quiet: bool = QuietOption,
) -> None:
    """Simulate a design: metrics table, drive torque, video, all in one run folder."""
    from workbench.config import load_design
    from workbench.errors import UserError
    from workbench.log import quiet_taichi
    from workbench.run import run_design, run_folder

    if design is None and resume is None:
        raise UserError("give the design file: workbench run DESIGN.yaml (or continue a run folder with "
                        "workbench run --resume RUN_FOLDER)")
    with quiet_taichi(quiet):
        if resume is not None:
            # no design (or "-"): the run's own resolved design (its --set overrides applied, its DXF path absolute)
            if design is None or design == Path("-"):
                design = resume / "design.resolved.yaml"
                if not design.is_file():
                    raise UserError(f"{resume} is not a run folder (it has no design.resolved.yaml); give the "
                                    "folder that the interrupted run printed, or the design file as well")
            d = load_design(design, set_ or [], command_line=True)
            result = run_design(d, resume, video=not no_video, quiet=quiet, resume=True)
        else:
            d = load_design(design, set_ or [], command_line=True)
            result = run_design(d, run_folder(d, out), video=not no_video, force=force, quiet=quiet)
        if quiet:
            typer.echo(result.folder)  # the one line a script needs


@app.command()
@_interruptible
def geometry(
    design: Path = typer.Argument(..., help="design YAML file"),
    set_: Optional[List[str]] = SetOption,
    out: Path = typer.Option(Path("geometry"), "--out", "-o", help="folder for <name>.dxf and <name>.png"),
) -> None:
    """Write the part's DXF and a PNG preview with its main dimensions, without simulating."""
    from workbench.cad.dxf_export import export_dxf
    from workbench.config import load_design
    from workbench.geometry.preview import render_preview
    from workbench.scene import part_for_design

    d = load_design(design, set_ or [], command_line=True)
    part, report = part_for_design(d)
    out.mkdir(parents=True, exist_ok=True)
    dxf = export_dxf(part, out / f"{d.name}.dxf")
    png = render_preview(part, out / f"{d.name}.png", title=d.name)
    if report:
        typer.echo(report)
    typer.echo(f"wrote {dxf}\nwrote {png}")


@app.command()
@_interruptible
def compare(
    designs: List[Path] = typer.Argument(..., help="one design (with --vary) or several design files"),
    vary: Optional[List[str]] = typer.Option(None, "--vary", "-v",
                                             help="key=v1,v2,... e.g. part.parameters.cell_length=9mm,11mm,13mm"),
    set_: Optional[List[str]] = SetOption,
    out: Path = typer.Option(Path("runs"), "--out", "-o",
                             help="folder for the variants' run folders and the compare-<hashes> folder"),
    force: bool = typer.Option(False, "--force", help="rerun variants even if an identical run has finished"),
    quiet: bool = QuietOption,
) -> None:
    """Run design variants and render them side by side in one video, with a metrics table."""
    from workbench.compare import compare_command

    compare_command(designs, vary or [], set_ or [], out, force=force, quiet=quiet, command_line=True)


@app.command()
@_interruptible
def study(
    study_file: Path = typer.Argument(..., help="study YAML file"),
    workers: Optional[int] = typer.Option(None, "--workers", "-j", help="local worker processes (default: cores)"),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler, e.g. tcp://host:8786"),
    out: Optional[Path] = typer.Option(
        None, "--out", "-o", help="study folder: runs, records, tables, plots, report (default: studies/<name>)"),
    quiet: bool = QuietOption,
) -> None:
    """Parameter study: runs in parallel (local processes or Dask), then tables, plots and a report."""
    from workbench.study import study_command

    code = study_command(study_file, workers=workers, scheduler=scheduler, out=out, quiet=quiet)
    if code:
        raise typer.Exit(code)


@app.command()
@_interruptible
def watch(
    design: Path = typer.Argument(..., help="design YAML file"),
    set_: Optional[List[str]] = SetOption,
    out: Path = typer.Option(Path("runs/watch"), "--out", "-o", help="folder for the preview run folders"),
    preview_time: Optional[str] = typer.Option("0.5 s", "--duration", help="simulated time of each preview"),
    once: bool = typer.Option(False, "--once", help="run one preview and exit (for scripts and tests)"),
) -> None:
    """Rerun a short preview whenever the design or a DXF it uses is saved."""
    from workbench.watch import watch_command

    watch_command(design, set_ or [], out, preview_time, once=once)


@app.command()
@_interruptible
def gui(
    design: Path = typer.Argument(..., help="design YAML file"),
    set_: Optional[List[str]] = SetOption,
) -> None:
    """Interactive window: live simulation, sliders for the main dimensions and speed."""
    from workbench.gui import gui_command

    gui_command(design, set_ or [])


@app.command()
@_interruptible
def validate(
    out: Optional[Path] = typer.Option(None, "--out", "-o",
                                       help="folder for validation.md and its plots (default: a new "
                                            "runs/validate-<time> folder; --out docs regenerates the committed "
                                            "report)"),
    fast: bool = typer.Option(False, "--fast", help="the quick subset CI runs"),
    case: Optional[List[str]] = typer.Option(None, "--case", help="run only this case (repeatable); into an "
                                                                  "existing report, only its section changes"),
) -> None:
    """Run the validation cases: each with its plot, measured figure, target and pass/fail, in one report."""
    from workbench.validate import run_validation

    report = run_validation(out, fast=fast, cases=tuple(case) if case else None)
    typer.echo(f"report: {report}")


@app.command()
@_interruptible
def lab(
    test: Path = typer.Argument(..., help="lab test YAML file (test: shear_box or brazilian, see designs/soil/)"),
    set_: Optional[List[str]] = typer.Option(None, "--set", "-s", help="override a key: overrides.friction=0.5"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="folder for metrics.json, series.csv and the "
                                                                  "plot (default runs/<name>)"),
    quiet: bool = QuietOption,
) -> None:
    """Run a soil lab test for calibration: a direct shear box (Mohr-Coulomb fit) or a Brazilian disc."""
    from workbench.lab import run_lab

    typer.echo(f"metrics: {run_lab(test, out, set_ or [], quiet=quiet)}")


@app.command()
@_interruptible
def propose(
    requirements: Path = typer.Argument(..., help="requirements YAML file (crop, spacing, speed, limits)"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="folder for the candidates (default: "
                                                                  "proposals/<name>)"),
    run_top: int = typer.Option(0, "--run", help="simulate the top N candidates and add their indices"),
    duration: str = typer.Option("5 s", "--duration", help="simulated time of each --run ('design': each "
                                                           "design's own run.duration)"),
    quiet: bool = QuietOption,
) -> None:
    """Candidate designs from requirements by seed-meter design rules: YAML, DXF, PNG and a rationale each."""
    from workbench.propose import propose_command

    propose_command(requirements, out=out, run=run_top, duration=None if duration == "design" else duration,
                    quiet=quiet)


@app.command()
@_interruptible
def optimise(
    spec: Path = typer.Argument(..., help="optimisation YAML file (design, variables, objectives, trials)"),
    workers: Optional[int] = typer.Option(None, "--workers", "-j", help="local worker processes (default: cores)"),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler, e.g. tcp://host:8786"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="study folder (default: optimise/<name>)"),
    no_compare: bool = typer.Option(False, "--no-compare", help="skip the start-against-best video"),
    quiet: bool = QuietOption,
) -> None:
    """DEM-driven optimisation (Optuna): trials on the local pool or Dask, resumable, with plots and a report."""
    from workbench.optimise import optimise_command

    code = optimise_command(spec, workers=workers, scheduler=scheduler, out=out, compare=not no_compare,
                            quiet=quiet)
    if code:
        raise typer.Exit(code)


def _usage_errors() -> tuple[type[BaseException], ...]:
    """The command-line parser's own errors: typer's (it carries its own click), and click's for a typer
    that uses the click package."""
    classes: list[type[BaseException]] = [typer.TyperException] if hasattr(typer, "TyperException") else []
    try:
        import click

        classes.append(click.exceptions.ClickException)
    except ImportError:
        pass
    return tuple(classes)


# errno -> what to do, for files the workbench cannot write (the --out folder, a full disk, a long name)
_WRITE_ADVICE = {
    errno.ENOSPC: "the disk is full; free some space or give another folder with --out, then run the command "
                  "again (finished results and the last checkpoint are kept)",
    errno.EDQUOT: "the disk quota is used up; free some space or give another folder with --out",
    errno.EACCES: "you may not write there; give a folder you can write to with --out",
    errno.EPERM: "you may not write there; give a folder you can write to with --out",
    errno.EROFS: "that file system is read-only; give another folder with --out",
    errno.ENOTDIR: "a file stands where a folder is needed; give a folder with --out (it is created if missing)",
    errno.EEXIST: "a file stands where a folder is needed; give a folder with --out (it is created if missing)",
    errno.EISDIR: "a folder stands where a file is needed; give another folder with --out",
    errno.ENAMETOOLONG: "a file or folder name is too long; use a shorter --out path, or a shorter name: in "
                        "the design (or study) file",
    errno.EFBIG: "the file is larger than this file system allows; write fewer snapshots (output.fps) or use "
                 "another folder with --out",
}


def _write_problem(error: OSError) -> str | None:
    advice = _WRITE_ADVICE.get(error.errno or 0)
    if advice is None:
        return None
    from workbench.errors import clip

    where = f" {clip(os.fsdecode(error.filename))}" if error.filename is not None else ""
    if error.filename2 is not None:
        where += f" -> {clip(os.fsdecode(error.filename2))}"
    return f"cannot write{where} ({error.strerror or os.strerror(error.errno or 0)}); {advice}"


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default: sys.argv); return the exit code (see the module's doc)."""
    from workbench.errors import SimulationError, UserError
    from workbench.run import Interrupted

    STATE["invoked"] = False
    try:
        code = app(args=argv, standalone_mode=False, prog_name="workbench")
    except UserError as e:
        if STATE["debug"]:
            raise
        typer.echo(f"error: {e}", err=True)
        return 2
    except SimulationError as e:
        if STATE["debug"]:
            raise
        typer.echo(str(e), err=True)  # SimulationError's text starts "simulation failed"
        return 3
    except Interrupted as e:
        typer.echo(str(e), err=True)
        return 130
    except (KeyboardInterrupt, _CommandInterrupted):
        typer.echo("interrupted", err=True)
        return 130
    except (typer.Exit, typer.Abort) as e:
        return 130 if isinstance(e, typer.Abort) else int(e.exit_code or 0)
    except _usage_errors() as e:
        message = e.format_message() if hasattr(e, "format_message") else str(e)
        context = getattr(e, "ctx", None)
        hint = f" (see '{context.command_path} --help')" if context is not None else " (see 'workbench --help')"
        if type(e).__name__ == "NoArgsIsHelpError":  # `workbench` alone: the help
            e.show()
            return 2
        typer.echo(f"error: {message}{hint}", err=True)
        return 2
    except OSError as e:
        problem = _write_problem(e)
        if problem is None or STATE["debug"]:
            raise
        typer.echo(f"error: {problem}", err=True)
        return 2
    if isinstance(code, int) and not isinstance(code, bool):
        if code == 130 and not STATE["invoked"]:  # Ctrl-C while typer read the command line
            typer.echo("interrupted", err=True)
        return code
    return 0


def entry() -> None:
    try:
        code = main()
    except KeyboardInterrupt:  # Ctrl-C outside a command (after it ended, or while typer started)
        sys.stderr.write("interrupted\n")
        code = 130
    sys.exit(code)


if _CATCH_START:
    signal.signal(signal.SIGINT, signal.default_int_handler)


if __name__ == "__main__":
    entry()
