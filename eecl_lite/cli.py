"""Command line: ``python -m eecl_lite train --env Lift --method eecl --seed 0 ...``.

Flags are generated from the config dataclasses, so a field, its flag and its help text can
never drift apart.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import Any

from eecl_lite.config import METHODS, ConfigError, EECLConfig, RunConfig, TD3Config, field_docs

__all__ = ["main", "build_parser", "config_from_args", "config_to_argv"]

_PARSERS: dict[str, Any] = {"int": int, "float": float, "str": str}
#: Exit status of ``train`` when another process is training the same run (EX_TEMPFAIL).
EXIT_LOCKED = 75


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
            group.add_argument(flag, type=int, nargs="+", default=default, metavar="N", help=help_text)
        else:
            kwargs: dict[str, Any] = {"type": _PARSERS[f.type], "default": default, "help": help_text}
            if f.name == "method":
                kwargs["choices"] = METHODS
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
    out.add_argument("--out", default="data/runs", help="run store folder (default: data/runs)")
    out.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True, help="show a progress bar with steps/s")
    out.add_argument("--torch-threads", type=int, default=1, help="torch threads for this process (default: 1; run independent runs as separate processes)")
    return parser


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """The ``RunConfig`` the parsed flags describe; raises ``ConfigError`` on a bad value."""
    values = vars(args)
    pick = lambda cls: {f.name: values[f.name] for f in dataclasses.fields(cls) if f.name in values}  # noqa: E731
    return RunConfig(**pick(RunConfig), td3=TD3Config(**pick(TD3Config)), eecl=EECLConfig(**pick(EECLConfig)))


def config_to_argv(config: RunConfig) -> list[str]:
    """The ``train`` flags that rebuild ``config`` (the inverse of ``config_from_args``)."""
    argv: list[str] = []
    for obj in (config, config.td3, config.eecl):
        for f in dataclasses.fields(obj):
            if f.name in ("td3", "eecl"):
                continue
            flag, value = "--" + f.name.replace("_", "-"), getattr(obj, f.name)
            if isinstance(value, bool):
                argv.append(flag if value else "--no-" + f.name.replace("_", "-"))
            elif isinstance(value, tuple):
                argv += [flag, *map(str, value)]
            else:
                argv += [flag, repr(value) if isinstance(value, float) else str(value)]
    return argv


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "train":
        try:
            config = config_from_args(args)
            if args.torch_threads < 1:
                raise ConfigError(f"torch_threads must be >= 1, got {args.torch_threads}")
        except ConfigError as err:
            parser._subparsers._group_actions[0].choices['train'].error(str(err))  # exit status 2, nothing written
        import torch

        torch.set_num_threads(args.torch_threads)
        from eecl_lite.train import train

        from eecl_lite.train import RunLocked

        try:
            run_dir = train(config, args.out, progress=args.progress)
        except RunLocked as err:
            print(f"{err}; not starting a second copy", file=sys.stderr)
            return EXIT_LOCKED
        except ConfigError as err:
            parser._subparsers._group_actions[0].choices['train'].error(str(err))
        print(run_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
