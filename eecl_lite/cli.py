"""Command line: ``python -m eecl_lite train --env Lift --method eecl --seed 0 ...``.

Flags are generated from the config dataclasses, so a field, its flag and its help text can
never drift apart.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from eecl_lite import method as method_registry
from eecl_lite.config import ARITHMETICS, ENV_BACKENDS, OBSERVATION_SETS, ConfigError, EECLConfig, RunConfig, TD3Config, field_docs
from eecl_lite.run_folder import EXIT_FAILED, EXIT_IO, EXIT_LOCKED, EXIT_NO_MEMORY, EXIT_PAUSED, RunLocked

__all__ = ["main", "build_parser", "config_from_args", "config_to_argv", "EXIT_LOCKED", "EXIT_PAUSED", "EXIT_FAILED"]


def _integer(text: str) -> int:
    """An integer flag: '2.5' and '1e13' are refused rather than truncated or turned into floats."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


_PARSERS: dict[str, Any] = {"int": _integer, "float": float, "str": str}


def _add_fields(group: argparse._ArgumentGroup, cls: type, skip: tuple[str, ...] = ()) -> None:
    docs = field_docs(cls)
    defaults = cls()
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        flag = "--" + f.name.replace("_", "-")
        default = getattr(defaults, f.name)
        help_text = f"{docs.get(f.name, '')} (default: {default})"
        if f.type == "bool":
            group.add_argument(flag, action=argparse.BooleanOptionalAction, default=default, help=help_text)
        elif f.type.startswith("tuple[int"):
            group.add_argument(flag, type=_integer, nargs="+", default=default, metavar="N", help=help_text)
        elif f.type.startswith("tuple[float"):
            group.add_argument(flag, type=float, nargs="*", default=default, metavar="X", help=help_text)
        else:
            kwargs: dict[str, Any] = {"type": _PARSERS[f.type], "default": default, "help": help_text}
            if f.name == "method":
                kwargs["choices"] = method_registry.names()
            if f.name == "observation_set":
                kwargs["choices"] = OBSERVATION_SETS
            if f.name == "env_backend":
                kwargs["choices"] = ENV_BACKENDS
            if f.name == "arithmetic":
                kwargs["choices"] = ARITHMETICS
            group.add_argument(flag, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m eecl_lite",
        description="TD3 and the EECL novelty bonus on robosuite Panda Lift or a Gymnasium task.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser(
        "train",
        help="train one run into the run store",
        description=(
            "Train one run. Its folder, OUT/<env>-<method>-s<seed>-<hash>, gets config.json, evals.csv "
            "and episodes.csv; a finished run is not trained again, and a stopped one resumes from its "
            "last checkpoint. Example: python -m eecl_lite train --env Pendulum-v1 --method eecl "
            "--total-steps 5000 --eval-every 1000 --eval-episodes 5 --out data/scratch"
        ),
    )
    _add_fields(train.add_argument_group("run"), RunConfig, skip=("td3", "eecl"))
    _add_fields(train.add_argument_group("TD3 (paper Section IV-C)"), TD3Config)
    _add_fields(train.add_argument_group("EECL (paper Section III)"), EECLConfig)
    out = train.add_argument_group("output")
    out.add_argument("--out", default="data/scratch", help="run store folder (default: data/scratch, never the committed data/runs)")
    out.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True, help="show a progress bar with steps/s")
    out.add_argument("--checkpoint-dir", default=None, help="checkpoint directory (default: $EECL_LITE_CHECKPOINTS or ~/.cache/eecl_lite/checkpoints)")
    out.add_argument("--stop-at", type=_integer, default=None, metavar="STEP", help=f"stop with a checkpoint at the first episode end at or after STEP (exit {EXIT_PAUSED})")
    out.add_argument("--retry-failed", action="store_true", help="train a run again that failed before (its failed.json and checkpoints are set aside)")
    out.add_argument("--restart", action="store_true", help="train from step 0 a run whose logs have no checkpoint to resume from (old logs moved to before-restart/)")
    return parser


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """The ``RunConfig`` the parsed flags describe; raises ``ConfigError`` on a bad value."""
    values = vars(args)
    pick = lambda cls: {f.name: values[f.name] for f in dataclasses.fields(cls) if f.name in values}  # noqa: E731
    return RunConfig(**pick(RunConfig), td3=TD3Config(**pick(TD3Config)), eecl=EECLConfig(**pick(EECLConfig)))


def config_to_argv(config: RunConfig) -> list[str]:
    """The ``train`` flags that rebuild ``config`` (the inverse of ``config_from_args``)."""
    return config.to_argv()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "train":
        train_parser = parser._subparsers._group_actions[0].choices["train"]  # type: ignore[union-attr]
        try:
            config = config_from_args(args)
        except ConfigError as err:
            train_parser.error(str(err))  # exit status 2, nothing written
        return _train(config, args)
    return 0


def _train(config: RunConfig, args: argparse.Namespace) -> int:
    """Train and map every outcome to one line and an exit status (README: when things go wrong)."""
    import signal

    from eecl_lite import checkpoints
    from eecl_lite import run_folder as rf
    from eecl_lite.train import Diverged, NoCheckpoint, StopRequest, train

    def request_stop(signum: int, frame: Any) -> None:
        if StopRequest.signal is not None:  # a second signal: stop now, resume from the last checkpoint
            raise KeyboardInterrupt
        StopRequest.signal = signum
        print(f"eecl_lite: {signal.Signals(signum).name}: stopping at the end of this episode with a checkpoint "
              "(send it again to stop at once)", file=sys.stderr)  # fmt: skip

    signal.signal(signal.SIGTERM, request_stop)
    signal.signal(signal.SIGINT, request_stop)
    folder = Path(args.out) / config.run_id()
    if args.retry_failed and (folder / rf.FAILED).exists():
        (folder / rf.FAILED).replace(folder / rf.FAILED_BEFORE)
        checkpoints.discard(checkpoints.checkpoint_dir(args.out, config.run_id(), args.checkpoint_dir))
    try:
        run_dir = train(config, args.out, progress=args.progress, checkpoint_root=args.checkpoint_dir, stop_at=args.stop_at, restart=args.restart)
    except RunLocked as err:
        print(f"eecl_lite: {err}; not starting a second copy", file=sys.stderr)
        return EXIT_LOCKED
    except Diverged as err:
        print(f"eecl_lite: run {config.run_id()} diverged: {err}; see {folder / rf.FAILED} (rerun with --retry-failed)", file=sys.stderr)
        return EXIT_FAILED
    except (ConfigError, NoCheckpoint) as err:
        print(f"eecl_lite: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"eecl_lite: interrupted; rerun the same command to resume {config.run_id()} from its last checkpoint", file=sys.stderr)
        return 130
    except MemoryError as err:
        print(f"eecl_lite: out of memory: {err}", file=sys.stderr)
        return EXIT_NO_MEMORY
    except OSError as err:  # permission, disk full, a file where a folder should be
        where = err.filename or args.out
        print(f"eecl_lite: cannot write {where}: {err.strerror or err}; nothing was lost: rerun to resume from the last checkpoint", file=sys.stderr)
        return EXIT_IO
    if StopRequest.signal is not None and not (run_dir / rf.RESULT).exists():
        print(f"eecl_lite: stopped at a checkpoint; rerun the same command to resume {run_dir}", file=sys.stderr)
        return 128 + StopRequest.signal
    if not (run_dir / rf.RESULT).exists():
        print(f"eecl_lite: paused at a checkpoint: {run_dir}", file=sys.stderr)
        return EXIT_PAUSED
    print(run_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
