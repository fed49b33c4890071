"""Command line: ``taichi-mpm run|compare|list``.

The only place besides the tests that calls ``ti.init``. Names typed by the
user are mapped to enums here, at the edge; bad input ends in one line on
stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from .app import OutputExistsError, prepare_folder
from .config import PARAMETER_HELP, Config, ConfigError, with_overrides
from .scenarios import SCENARIOS, get_scenario
from .schemes import SCHEME_HELP, Scheme

log = logging.getLogger("taichi_mpm")

ARCHES = ("cpu", "cuda", "vulkan", "metal")
EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3


class CliError(Exception):
    """Bad input found at the command line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as for every bad input
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def init_taichi(arch: str = "cpu", precision: str = "f64") -> None:
    """``ti.init`` for ``arch`` and ``precision``, unless Taichi already runs with both."""
    import taichi as ti

    fp = ti.f64 if precision == "f64" else ti.f32
    target = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan, "metal": ti.metal}[arch]
    impl = ti.lang.impl
    if impl.get_runtime().prog is not None:
        cfg = impl.current_cfg()
        same_arch = (arch == "cpu" and cfg.arch in (ti.x64, ti.arm64)) or cfg.arch == target
        if same_arch and cfg.default_fp == fp:
            return
    ti.init(arch=target, default_fp=fp, log_level=ti.WARN)


def parse_sets(pairs: Sequence[str]) -> dict[str, str]:
    """``["name=value", ...]`` -> ``{name: value}``; malformed items are errors."""
    out = {}
    for item in pairs:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise CliError(f"--set '{item}' is malformed: expected name=value, e.g. cell_size=0.25")
        out[name.strip()] = value.strip()
    return out


def parse_schemes(text: str) -> list[Scheme]:
    """Comma-separated scheme names -> members (at least one, no repeats)."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise CliError(f"--schemes '{text}' names no scheme: use e.g. standard,selective")
    try:
        schemes = [Scheme.from_label(n) for n in names]
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if len(set(schemes)) != len(schemes):
        raise CliError(f"--schemes '{text}' repeats a scheme")
    return schemes


def resolve_config(scenario: str, sets: Sequence[str]) -> Config:
    """The scenario's configuration with the ``--set`` overrides applied."""
    return with_overrides(get_scenario(scenario).config, parse_sets(sets))


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario name (see 'taichi-mpm list')")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                   help="override a parameter (repeatable), e.g. --set cell_size=0.25")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--arch", choices=ARCHES, default="cpu", help="Taichi backend")
    p.add_argument("--precision", choices=("f64", "f32"), default="f64",
                   help="floating-point precision of all fields")
    p.add_argument("--no-frames", action="store_true", help="do not write PNG frames")
    p.add_argument("--overwrite", action="store_true",
                   help="replace a non-empty output folder")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("-v", "--verbose", action="store_true", help="log more")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``taichi-mpm``."""
    fmt = argparse.ArgumentDefaultsHelpFormatter
    parser = _Parser(prog="taichi-mpm", formatter_class=fmt,
                     description="Explicit MPM sandbox: standard vs selective integration "
                                 "(Andersen, Andersen & Damkilde, NSCM-22, 2009).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p_run = sub.add_parser("run", formatter_class=fmt, help="run one scheme on a scenario")
    _add_common(p_run)
    p_run.add_argument("--scheme", default="standard",
                       help="integration scheme: " + ", ".join(s.label for s in Scheme))
    p_cmp = sub.add_parser("compare", formatter_class=fmt,
                           help="run several schemes on a scenario and draw them side by side")
    _add_common(p_cmp)
    p_cmp.add_argument("--schemes", default="standard,selective",
                       help="comma-separated schemes: " + ", ".join(s.label for s in Scheme))
    p_study = sub.add_parser("study", formatter_class=fmt,
                             help="verification study: convergence, stability or timestep")
    p_study.add_argument("name", choices=("convergence", "stability", "timestep"))
    p_study.add_argument("--out", type=Path, required=True, help="output folder")
    p_study.add_argument("--schemes", default=",".join(s.label for s in Scheme),
                         help="comma-separated schemes")
    p_study.add_argument("--cell-sizes", default=None,
                         help="comma-separated cell sizes in m (convergence: 0.5,0.25,0.125; "
                              "stability: 0.5,0.25; timestep: 0.5)")
    p_study.add_argument("--arch", choices=ARCHES, default="cpu", help="Taichi backend")
    p_study.add_argument("--precision", choices=("f64", "f32"), default="f64",
                         help="floating-point precision of all fields")
    p_study.add_argument("--overwrite", action="store_true", help="replace a non-empty output folder")
    p_study.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    p_study.add_argument("-v", "--verbose", action="store_true", help="log every case")
    sub.add_parser("list", formatter_class=fmt, help="list scenarios, schemes and parameters")
    return parser


def parse_cell_sizes(text: str | None) -> list[float] | None:
    """Comma-separated positive cell sizes, or None for the study's default."""
    if text is None:
        return None
    try:
        sizes = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise CliError(f"--cell-sizes '{text}' is malformed: expected numbers, e.g. 0.5,0.25") from None
    if not sizes or any(not (s > 0 and s < float("inf")) for s in sizes):
        raise CliError(f"--cell-sizes '{text}' is out of range: each must be finite and > 0")
    return sizes


def run_study(args: argparse.Namespace) -> int:
    """``taichi-mpm study NAME``."""
    from .studies import STUDIES, markdown, write_study

    try:
        schemes = parse_schemes(args.schemes)
        sizes = parse_cell_sizes(args.cell_sizes)
        prepare_folder(args.out, args.overwrite)
    except (CliError, OutputExistsError) as exc:
        print(f"taichi-mpm: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    init_taichi(args.arch, args.precision)
    kwargs: dict = {"schemes": schemes}
    if sizes is not None:
        if args.name == "timestep":
            if len(sizes) != 1:
                print("taichi-mpm: error: --cell-sizes for timestep takes one value", file=sys.stderr)
                return EXIT_BAD_INPUT
            kwargs["cell_size"] = sizes[0]
        else:
            kwargs["cell_sizes"] = sizes
    result = STUDIES[args.name](**kwargs)
    write_study(result, args.out)
    if not args.quiet:
        print(markdown(result))
        print(f"wrote {args.out}")
    return 0


def list_text() -> str:
    """What ``taichi-mpm list`` prints."""
    lines = ["scenarios:"]
    lines += [f"  {s.name:22s} {s.description}" for s in SCENARIOS.values()]
    lines += ["", "schemes:"]
    lines += [f"  {s.label:22s} {SCHEME_HELP[s]}" for s in Scheme]
    lines += ["", "parameters (--set NAME=VALUE; default = cantilever-elastic):"]
    defaults = Config().to_dict()
    lines += [f"  {name:20s} {str(defaults[name]):>14s}  {text}" for name, text in PARAMETER_HELP.items()]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    args = build_parser().parse_args(argv)
    if args.command == "list":
        print(list_text())
        return 0
    logging.basicConfig(level=logging.DEBUG if args.verbose else
                        (logging.ERROR if args.quiet else logging.WARNING),
                        format="%(message)s")
    if args.command == "study":
        return run_study(args)
    try:
        config = resolve_config(args.scenario, args.sets)
        schemes = (parse_schemes(args.scheme) if args.command == "run"
                   else parse_schemes(args.schemes))
        if args.command == "run" and len(schemes) != 1:
            raise CliError(f"--scheme '{args.scheme}' must name exactly one scheme")
        prepare_folder(args.out, args.overwrite)
    except (ConfigError, CliError, OutputExistsError) as exc:
        print(f"taichi-mpm: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    init_taichi(args.arch, args.precision)
    from .app import compare_schemes, diagnostics_table, run_case, summary_table

    if args.command == "run":
        result = run_case(config, schemes[0], args.scenario, args.out, frames=not args.no_frames)
        results = {schemes[0].label: result}
    else:
        results = compare_schemes(config, schemes, args.scenario, args.out,
                                  frames=not args.no_frames)
    if not args.quiet:
        print(summary_table(results))
        print()
        print(diagnostics_table(results))
        print(f"wrote {args.out}")
    failed = [r for r in results.values() if not r.ok]
    for r in failed:
        f = r.summary["failure"]
        print(f"taichi-mpm: error: run '{r.summary['scheme']}' failed at step {f['step']} "
              f"(t = {f['t']:.6g} s): {f['reason']}", file=sys.stderr)
    return EXIT_RUN_FAILED if failed else 0
