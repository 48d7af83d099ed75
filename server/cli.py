"""The ``adaptlab`` command line.

adaptlab serve [--host H] [--port P] [--lessons DIR]   the lab on http://127.0.0.1:8000
adaptlab run LESSON.yaml [--controller NAME ...] [--set key.path=value ...]
             [--duration S] [--out FILE.csv|FILE.json]   headless, JSON summary per run
                                                        (CSV layout: server/headless.py)
             [--at T:KEY=VALUE ...] [--record RUN.json]  timed changes; the run file
adaptlab sweep LESSON.yaml --grid KEY=V1,V2|A..B ... --metric EXPR ... --out F.csv|.parquet
             [--duration S] [--workers N] [--ray ADDRESS] [--plot F.png]
                                                        one row per grid point (server/sweep.py)
adaptlab replay RUN.json [--until T] [--out FILE]       regenerate a run file's signals
adaptlab export RUN.json --out FILE.html|.csv|.json [--fps 30]
                                                        a run as one offline HTML page
                                                        (3D, plots, changes), or its signals
adaptlab check [PATH ...] [--no-self-test]              validate lessons, self-test their
                                                        tasks, run each step's expect: claims
                                                        headless (exit 1 on error)
adaptlab class add CODE [--name N] | class list        the classes students join
adaptlab grades [--class CODE] [--out FILE.csv]         the gradebook (Canvas/Moodle CSV)
adaptlab approx                                         paper 000 Sec. 5.3 as JSON
adaptlab schema                                         regenerate lessons/lesson.schema.json
adaptlab studio LESSON.yaml [--port 8080] [--lessons DIR] [--host H --allow-remote]
                                                        instructor's studio (viser), token-locked
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from adaptlab.server.settings import BUNDLED_LESSONS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="adaptlab", description="Adaptive Control Lab")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("serve", help="start the lab server")
    p.add_argument("--host", default=None, help="interface (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="port (default 8000)")
    p.add_argument("--lessons", type=Path, default=None, help="lessons directory")
    p.set_defaults(func=_serve)

    p = sub.add_parser("run", help="run a lesson's experiment headless")
    p.add_argument("lesson", type=Path)
    p.add_argument(
        "--controller",
        action="append",
        default=None,
        help="controller name (repeatable); default: every controller",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        help="override a lesson key, e.g. experiment.controllers.augmented_nn.E=50",
    )
    p.add_argument("--duration", type=float, default=None, help="seconds (default: lesson's)")
    p.add_argument("--out", type=Path, default=None, help="write every signal (.csv or .json)")
    p.add_argument(
        "--at",
        action="append",
        default=[],
        metavar="T:KEY=VALUE",
        help="change a control (its id or path) or a parameter path at T simulated seconds, "
        "e.g. 5:controller.jump_nodes=0 (repeatable; runs the lesson's live runs)",
    )
    p.add_argument("--record", type=Path, default=None, help="write the run file (JSON)")
    p.set_defaults(func=_run)

    p = sub.add_parser("sweep", help="run a lesson over a grid of values, one row per run")
    p.add_argument("lesson", type=Path)
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...|KEY=A..B",
                   help="an axis (repeatable; the runs are the Cartesian product): a control "
                   "id, a lesson key, a parameter path, seed or variant")
    p.add_argument("--metric", action="append", default=[], metavar="EXPRESSION",
                   help='a check-language value per run, e.g. "rms(run.pd.e[1], last=2 s)"')
    p.add_argument("--duration", type=float, default=None, help="seconds (default: lesson's)")
    p.add_argument("--workers", type=int, default=None,
                   help="processes (default: one per CPU; 1 runs in this process)")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run on Ray: auto, an address, or local (pip install 'adaptlab[ray]')")
    p.add_argument("--out", type=Path, required=True, help="the table: FILE.csv or FILE.parquet")
    p.add_argument("--plot", type=Path, default=None, help="a PNG of each metric (matplotlib)")
    p.set_defaults(func=_sweep)

    p = sub.add_parser("replay", help="regenerate the signals of a run file")
    p.add_argument("runfile", type=Path)
    p.add_argument("--out", type=Path, default=None, help="write every signal (.csv or .json)")
    p.add_argument("--until", type=float, default=None, help="stop at T simulated seconds")
    p.add_argument("--lessons", type=Path, default=None,
                   help="where to compare the lesson file (default: the bundled lessons)")
    p.set_defaults(func=_replay)

    p = sub.add_parser("export", help="a run file as one offline HTML page, or its signals")
    p.add_argument("runfile", type=Path)
    p.add_argument("--out", type=Path, required=True,
                   help="FILE.html: the page (3D, plots, changes); FILE.csv|.json: every signal")
    p.add_argument("--fps", type=float, default=30.0,
                   help="poses per simulated second in the page (default 30)")
    p.set_defaults(func=_export)

    p = sub.add_parser("check", help="validate lesson files")
    p.add_argument("paths", nargs="*", type=Path, help="files or directories (default lessons/)")
    p.add_argument(
        "--no-self-test",
        action="store_true",
        help="skip the headless runs of task solutions and step claims "
        "(the schema and every expression are still checked)",
    )
    p.set_defaults(func=_check)

    from adaptlab.server.gradebook import add_classroom_commands

    add_classroom_commands(sub)

    p = sub.add_parser("approx", help="paper 000 Sec. 5.3: approximating jump functions")
    p.add_argument("--iterations", type=int, default=None)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_approx)

    p = sub.add_parser("lessons", help="the bundled lessons: copy them to edit your own")
    lessons_sub = p.add_subparsers(dest="lessons_command", required=True)
    q = lessons_sub.add_parser("init", help="copy the bundled lessons into DIR")
    q.add_argument("dir", type=Path)
    q.add_argument("--force", action="store_true",
                   help="overwrite lesson files of the same name already in DIR")
    q.set_defaults(func=_lessons_init)

    p = sub.add_parser("schema", help="regenerate lessons/lesson.schema.json")
    p.set_defaults(func=_schema)

    p = sub.add_parser("studio", help="instructor's studio (viser) for one lesson")
    p.add_argument("lesson", type=Path)
    p.add_argument("--host", default="127.0.0.1",
                   help="interface (default 127.0.0.1; any other needs --allow-remote)")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --host other machines can reach (the token is still needed)")
    p.add_argument("--lessons", type=Path, default=None,
                   help="directory 'Save lesson' writes into (default: the lesson's own)")
    p.set_defaults(func=_studio)

    args = parser.parse_args(argv)
    # Every subparser carries its handler, so none can be registered without one.
    return int(args.func(args))


def _lessons_init(args) -> int:
    """Copy every bundled lesson (and the lesson schema, for an editor's completion) into
    ``args.dir``, refusing to overwrite an instructor's file unless ``--force``."""
    import shutil

    sources = sorted(BUNDLED_LESSONS.glob("*.yaml")) + [BUNDLED_LESSONS / "lesson.schema.json"]
    target: Path = args.dir
    if target.exists() and not target.is_dir():
        print(f"adaptlab lessons init: {target} exists and is not a directory", file=sys.stderr)
        return 2
    clashes = [s.name for s in sources if (target / s.name).exists()]
    if clashes and not args.force:
        print(f"adaptlab lessons init: {target} already has {', '.join(clashes)}; nothing "
              "copied (--force overwrites them)", file=sys.stderr)  # fmt: skip
        return 2
    target.mkdir(parents=True, exist_ok=True)
    for source in sources:
        shutil.copyfile(source, target / source.name)
    print(f"copied {len(sources) - 1} lessons and lesson.schema.json into {target}\n"
          f"edit them, check them with `adaptlab check {target}`, and serve them with "
          f"`adaptlab serve --lessons {target}`")  # fmt: skip
    return 0


def _serve(args) -> int:
    from pydantic import ValidationError

    from adaptlab.server.app import run_server
    from adaptlab.server.startup import MissingAssetsError, PortUnavailableError

    try:
        run_server(host=args.host, port=args.port, lessons_dir=args.lessons)
    except (PortUnavailableError, MissingAssetsError) as exc:
        print(exc, file=sys.stderr)
        return 2
    except ValidationError as exc:
        print(f"adaptlab serve: invalid settings (arguments or ADAPTLAB_*):\n{exc}",
              file=sys.stderr)  # fmt: skip
        return 2
    return 0


def _run(args) -> int:
    from adaptlab.server.headless import run_headless, summarize, write_signals
    from adaptlab.server.lesson import LessonError, load_lesson

    try:
        lesson = load_lesson(args.lesson, overrides=args.set)
    except LessonError as exc:
        print(exc, file=sys.stderr)
        return 1
    names = args.controller
    if names:
        missing = [n for n in names if n not in lesson.experiment.controllers]
        if missing:
            print(
                f"{args.lesson}: no controller {', '.join(missing)} (the lesson has "
                f"{', '.join(lesson.experiment.controllers)})",
                file=sys.stderr,
            )
            return 1
    if args.duration is not None and not (0 < args.duration <= 3600):
        print(f"--duration: expected seconds in (0, 3600], got {args.duration}", file=sys.stderr)
        return 1
    if args.at or args.record:
        return _record(args, lesson, names)
    results = run_headless(lesson.experiment, names, args.duration)
    for res in results.values():
        print(json.dumps(summarize(res)))
    if args.out:
        write_signals(results, args.out)
    return 0 if all(r.diverged is None for r in results.values()) else 2


def _sweep(args) -> int:
    """``adaptlab sweep``: server/sweep.py (exit 2 when an argument is wrong, nothing run)."""
    from adaptlab.server.sweep import sweep_command

    return sweep_command(args.lesson, args.grid, args.metric, args.out, duration=args.duration,
                         workers=args.workers, ray=args.ray, plot=args.plot)  # fmt: skip


def _record(args, lesson, names) -> int:
    """``adaptlab run --at ... --record``: the lesson's live runs with timed changes."""
    from adaptlab.server.headless import summarize, write_signals
    from adaptlab.server.lesson_file import LessonError, read_file
    from adaptlab.server.runfile import RunFileError, record, replay

    if args.set:
        print("--set changes the lesson itself, which a run file could not replay; use "
              "--at 0:KEY=VALUE for a value from the start", file=sys.stderr)  # fmt: skip
        return 1
    if names:
        print("--controller: --at and --record run the lesson's live runs "
              f"({', '.join(lesson.runs)})", file=sys.stderr)  # fmt: skip
        return 1
    until = args.duration if args.duration is not None else lesson.experiment.duration
    try:
        events = [timed_change(item, lesson) for item in args.at]
        events.sort(key=lambda e: e["row"])
        text = read_file(args.lesson, str(args.lesson))
        run = record(args.lesson.stem, text, lesson, until=until, events=events)
    except (RunFileError, LessonError, ValueError) as exc:
        print(exc, file=sys.stderr)
        return 1
    results = replay(run)
    for res in results.values():
        print(json.dumps(summarize(res)))
    if args.record:
        args.record.write_text(run.dumps())
    if args.out:
        write_signals(results, args.out)
    return 0 if all(r.diverged is None for r in results.values()) else 2


def timed_change(item: str, lesson) -> dict:
    """``T:KEY=VALUE`` -> a run-file event. KEY is a control id, or a parameter path: a
    path exactly one control is bound to becomes that control (its range and target
    apply)."""
    from adaptlab.server.lesson_file import load_yaml

    when, sep, change = item.partition(":")
    key, eq, raw = change.partition("=")
    try:
        t = float(when)
    except ValueError:
        t = math.nan
    if not sep or not eq or not key or not (0 <= t <= 3600):
        raise ValueError(f"--at {item}: expected T:KEY=VALUE with T in seconds, "
                         "e.g. 5:controller.jump_nodes=0")  # fmt: skip
    _, value = load_yaml(raw, "--at")
    row = round(t / float(lesson.experiment.dt))
    controls = {c.id: c for c in lesson.controls}
    bound = [c.id for c in lesson.controls if c.path == key]
    if key in controls or len(bound) == 1:
        return {"row": row, "control": key if key in controls else bound[0], "value": value}
    return {"row": row, "path": key, "value": value}


def _open_run(path: Path, lessons: Path):
    """The run file at ``path`` (None after printing why it cannot be read), with a note
    for each thing its reader should know (server.runfile.replay_notes)."""
    from adaptlab.server.runfile import RunFileError, read_run_file, replay_notes

    try:
        run = read_run_file(path)
    except RunFileError as exc:
        print(exc, file=sys.stderr)
        return None
    for note in replay_notes(run, lessons):
        print(f"note: {note}", file=sys.stderr)
    return run


def _replay(args) -> int:
    from adaptlab.server.headless import summarize, write_signals
    from adaptlab.server.runfile import replay

    if args.until is not None and not (0 < args.until <= 3600):
        print(f"--until: expected seconds in (0, 3600], got {args.until}", file=sys.stderr)
        return 1
    run = _open_run(args.runfile, args.lessons or BUNDLED_LESSONS)
    if run is None:
        return 1
    results = replay(run, args.until)
    for res in results.values():
        print(json.dumps(summarize(res)))
    if args.out:
        write_signals(results, args.out)
    return 0 if all(r.diverged is None for r in results.values()) else 2


def _export(args) -> int:
    from adaptlab.server.export import export_run

    if not (0 < args.fps <= 240):
        print(f"--fps: expected frames per second in (0, 240], got {args.fps}", file=sys.stderr)
        return 1
    run = _open_run(args.runfile, BUNDLED_LESSONS)
    if run is None:
        return 1
    try:
        written = export_run(run, args.out, args.fps)
    except (OSError, ValueError) as exc:
        print(f"adaptlab export: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {written.path} ({written.size / 1e6:.2f} MB) in {written.seconds:.1f} s")
    return 0


def _check(args) -> int:
    from adaptlab.server.expectations import check_expectations
    from adaptlab.server.grading import check_tasks
    from adaptlab.server.lesson import LessonError, load_lesson
    from adaptlab.server.simulations import check_against_simulations

    paths = args.paths or [BUNDLED_LESSONS]
    files: list[Path] = []
    for p in paths:
        files.extend(sorted(p.glob("*.yaml")) if p.is_dir() else [p])
    n_bad = 0
    for f in files:
        try:
            lesson = load_lesson(f)
            issues = check_against_simulations(lesson, str(f))
            if not issues:
                self_test = not args.no_self_test
                issues = check_tasks(lesson, str(f), self_test)
                issues += check_expectations(lesson, str(f), self_test)
        except LessonError as exc:
            issues = exc.issues
        for issue in issues:
            print(issue)
        n_bad += bool(issues)
        if not issues:
            print(f"{f}: ok")
    return 1 if n_bad or not files else 0


def _approx(args) -> int:
    from adaptlab.sim.approximators.jump_fit import paper_experiment

    kwargs = {"seed": args.seed}
    if args.iterations:
        kwargs["iterations"] = args.iterations
    print(json.dumps(paper_experiment(**kwargs), indent=2))
    return 0


def _schema(args) -> int:
    from adaptlab.server.lesson import SCHEMA_PATH, write_schema

    write_schema()
    print(f"wrote {SCHEMA_PATH}")
    return 0


def _studio(args) -> int:
    from pydantic import ValidationError

    from adaptlab.server.lesson import LessonError
    from adaptlab.server.settings import Settings
    from adaptlab.server.studio import StudioError, check_bind_host, run_studio

    try:
        check_bind_host(args.host, args.allow_remote)
        settings = Settings()
        run_studio(args.lesson, args.host, args.port, allow_remote=args.allow_remote,
                   lessons_dir=args.lessons, settings=settings)
    except LessonError as exc:
        print(exc, file=sys.stderr)
        return 1
    except StudioError as exc:
        print(exc, file=sys.stderr)
        return 2
    except ValidationError as exc:
        print(f"adaptlab studio: the ADAPTLAB_* settings are invalid:\n{exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
