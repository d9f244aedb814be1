"""``ccm-opt assess``: a law's safety over the encounters of a model file, with intervals.

The sub-command for :func:`~ccm_opt.studies.safety.assessment.assess`: an encounter model
read from a TOML file (:func:`~ccm_opt.studies.safety.model_file.read_model`, its
``[proposal]`` too), a number of encounters and a seed; the per-encounter table written as
Parquet, the estimates and the counts printed. The chunks are flown in this process, on
local worker processes (``--workers N``) or on a Dask cluster (``--scheduler ADDRESS``), as
``ccm-opt sweep`` flies its chunks: the same rows on each.
"""

from __future__ import annotations

import sys

import pandas as pd

from .._validation import check_output_path, path_value, whole_number
from ..errors import InvalidParameterError
from ..sim.guidance.base import TRANSITIONS
from ..sim.guidance.planar import MANEUVERS
from ..sim.replay.batch import ENGINES
from ..studies.safety.assessment import (
    ASSESSMENT_CHUNK,
    ASSESSMENT_ESTIMATES,
    SAMPLING_METHODS,
    assess,
)
from ..studies.safety.estimators import FAILURE_POLICIES
from ..studies.safety.model_file import read_model, read_proposal
from ._exit import EPILOG, EXIT_INTERRUPTED

__all__ = ["add_assess_command", "assessment_text", "run_assess"]


def add_assess_command(subparsers) -> None:
    """Register ``ccm-opt assess`` on an ``argparse`` sub-parser collection.

    ``ccm-opt assess --model FILE.toml --encounters N --seed S --output table.parquet
    [--method sobol|random] [--maneuver curvature|sharp] [--confidence C]
    [--failures event|exclude] [--no-proposal] [--t-final T] [--dt DT]
    [--engine auto|batch|single] [--transition heading|distance]
    [--store DIR [--resume]] [--chunk-size N] [--workers N | --scheduler ADDRESS]``

    Parameters
    ----------
    subparsers : argparse sub-parser collection
        From ``ArgumentParser.add_subparsers()``.

    Returns
    -------
    None

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.assess import add_assess_command
    >>> parser = argparse.ArgumentParser()
    >>> add_assess_command(parser.add_subparsers())
    >>> args = parser.parse_args(["assess", "--model", "m.toml", "--encounters", "8",
    ...                           "--seed", "1", "--output", "t.parquet"])
    >>> args.method, args.confidence, args.maneuver, args.workers, args.scheduler
    ('sobol', 0.95, 'curvature', None, None)
    """
    p = subparsers.add_parser(
        "assess",
        help="assess a law's safety over the encounters of a model file (P(NMAC), risk ratio)",
        description="Sample encounters from a TOML encounter model, fly each with the law and "
        "straight, and estimate P(NMAC), P(loss of well-clear) and the risk ratio with their "
        "confidence intervals.",
        epilog=EPILOG,
    )
    p.add_argument("--model", required=True, help="the encounter model, a TOML file")
    p.add_argument("--encounters", type=int, required=True, help="how many (a power of 2)")
    p.add_argument("--seed", type=int, required=True, help="the sample's seed (>= 0)")
    p.add_argument("--output", required=True, help="the per-encounter table, a .parquet file")
    p.add_argument("--method", choices=SAMPLING_METHODS, default="sobol")
    p.add_argument("--maneuver", choices=MANEUVERS, default="curvature")
    p.add_argument("--confidence", type=float, default=0.95, help="interval level (0.95)")
    p.add_argument(
        "--failures",
        choices=FAILURE_POLICIES,
        default="event",
        help="a failed flight is an event (default) or left out of the denominators",
    )
    p.add_argument(
        "--no-proposal",
        action="store_true",
        help="sample the nominal model even if the file has a [proposal]",
    )
    p.add_argument("--t-final", type=float, default=None, help="end of every flight [s]")
    p.add_argument("--dt", type=float, default=0.01, help="sample step of the flights [s]")
    p.add_argument("--engine", choices=ENGINES, default="auto")
    p.add_argument("--transition", choices=TRANSITIONS, default="heading")
    p.add_argument("--store", help="checkpoint folder: one Parquet file per finished chunk")
    p.add_argument("--resume", action="store_true", help="carry on the assessment in --store")
    p.add_argument(
        "--chunk-size",
        type=int,
        default=ASSESSMENT_CHUNK,
        help=f"encounters per chunk ({ASSESSMENT_CHUNK})",
    )
    p.add_argument("--workers", type=int, help="local worker processes (default serial)")
    p.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    p.set_defaults(run=run_assess)


def assessment_text(result) -> str:
    """The estimates and the counts of a :class:`SafetyAssessment`, as ``ccm-opt`` prints them.

    Parameters
    ----------
    result : SafetyAssessment
        An assessment.

    Returns
    -------
    str
        A first line (encounters, flown, failed, the intervals' level, the time), the table
        of :meth:`SafetyAssessment.summary` (numbers to six significant digits, one row per
        estimate, named as its field), a line saying what each row is, and the counts.

    Examples
    --------
    >>> from ccm_opt.cli.assess import assessment_text
    >>> from ccm_opt.studies.safety.assessment import assess
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> model = EncounterModel(own_vertical_rate=0.0, intruder_vertical_rate=0.0,
    ...                        turn_probability=0.0, vertical_change_probability=0.0,
    ...                        t_cpa=20.0, detection_distance=400.0)
    >>> text = assessment_text(assess(model, 2, seed=1, t_final=40.0, dt=0.1))
    >>> text.splitlines()[1].split()[:3]
    ['estimate', 'lower', 'upper']
    """
    head = repr(result).removeprefix("<SafetyAssessment: ").removesuffix(">")
    summary = result.summary()
    summary["events"] = [("-" if e is pd.NA else str(e)) for e in summary["events"]]
    table = summary.to_string(float_format="{:.6g}".format)
    meaning = "\n".join(f"  {name}: {what}" for name, what in ASSESSMENT_ESTIMATES.items())
    counts = ", ".join(f"{k} {v}" for k, v in result.counts().items())
    return f"assess: {head}\n{table}\n{meaning}\ncounts: {counts}"


def run_assess(args) -> int:
    """Run ``ccm-opt assess`` for parsed ``args``; print the estimates; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed by the parser of :func:`add_assess_command`.

    Returns
    -------
    int
        0 once the table is written and the estimates printed (failed flights are counted
        in the result, not an error); 130 when Ctrl-C stopped the flights, the finished
        chunks kept in ``--store`` (one line on standard error says so).

    Raises
    ------
    InvalidParameterError
        Before any flight: ``--output`` not a writable ``.parquet`` file, ``--model`` not a
        readable TOML model (a bad key named as its dotted path, with the file and the
        table), ``--encounters`` below 1, ``--seed`` below 0, and every value
        :func:`~ccm_opt.studies.safety.assessment.assess` refuses (named by its flag at
        ``ccm-opt``'s edge: ``--confidence``, ``--t-final``, ``--dt``, ``--workers``,
        ``--scheduler``: below 1, both given, a scheduler that cannot be reached).
    SweepIncompleteError
        When whole chunks failed (a lost worker); the finished ones are in ``--store``.

    Examples
    --------
    >>> import argparse, contextlib, io, pathlib, tempfile
    >>> from ccm_opt.cli.assess import add_assess_command
    >>> parser = argparse.ArgumentParser()
    >>> add_assess_command(parser.add_subparsers())
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> model = folder / "model.toml"
    >>> _ = model.write_text("own_vertical_rate = 0.0\\nintruder_vertical_rate = 0.0\\n"
    ...                      "turn_probability = 0.0\\nvertical_change_probability = 0.0\\n"
    ...                      "t_cpa = 20.0\\ndetection_distance = 400.0\\n")
    >>> args = parser.parse_args(["assess", "--model", str(model), "--encounters", "2",
    ...                           "--seed", "1", "--output", str(folder / "t.parquet"),
    ...                           "--t-final", "40", "--dt", "0.1"])
    >>> with contextlib.redirect_stdout(io.StringIO()) as out:
    ...     code = args.run(args)
    >>> code, out.getvalue().splitlines()[0].startswith("assess: 2 encounters")
    (0, True)
    """
    out = check_output_path("--output", args.output, [".parquet"])
    n = whole_number("--encounters", args.encounters)
    seed = whole_number("--seed", args.seed, minimum=0)
    path = path_value("--model", args.model)
    try:
        model = read_model(path)
        proposal = None if args.no_proposal else read_proposal(path)
    except InvalidParameterError as err:
        if err.parameter == "path":  # the file itself: said with its flag
            raise InvalidParameterError("--model", err.value, err.reason) from None
        raise
    try:
        result = assess(
            model,
            n,
            seed=seed,
            method=args.method,
            proposal=proposal,
            maneuver=args.maneuver,
            confidence=args.confidence,
            failures=args.failures,
            engine=args.engine,
            t_final=args.t_final,
            dt=args.dt,
            transition=args.transition,
            chunk_size=args.chunk_size,
            store=args.store,
            resume=args.resume,
            workers=args.workers,
            scheduler=args.scheduler,
        )
    except KeyboardInterrupt:
        kept = f"; finished chunks are in {args.store}: rerun with --resume" if args.store else ""
        print(f"ccm-opt: assess interrupted{kept}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(assessment_text(result))
    result.to_parquet(out)
    if result.store is not None:
        print(
            f"store {result.store}: {result.chunks_computed} chunks flown, "
            f"{result.chunks_reused} reused"
        )
    print(f"table written to {out} ({len(result)} rows)")
    return 0
