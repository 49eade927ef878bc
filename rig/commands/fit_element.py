"""The element-level branch of ``rig fit``: a damper model fitted to bench tests (force from motion)."""

from __future__ import annotations

import json

UTFSM_SPLIT_HELD = ("10mm1Hz0x5A", "25mm0x5Hz", "2mm5Hz")


def split_element_files(args):
    """Training and held-out files; without --held-out, the UTFSM split of the README (every current in
    training; other amplitudes, frequencies and one current held out), else the last file."""
    from control.errors import ConfigError

    files = list(args.files)
    if args.held_out is not None:
        return files, list(args.held_out)
    held = [f for f in files if any(k in f.name for k in UTFSM_SPLIT_HELD)]
    train = [f for f in files if f not in held]
    if not train or not held:
        if len(files) < 2:
            return files, []
        train, held = files[:-1], files[-1:]
    if not train:
        raise ConfigError("no training tests left")
    return train, held


def load_element_split(args):
    """(training files, held-out files, training tests, held-out tests) for the element branch."""
    from rig.data_import import load_element_test, parse_column_map

    mapping = parse_column_map(args.columns)
    train_f, held_f = split_element_files(args)
    return (train_f, held_f, [load_element_test(f, mapping) for f in train_f],
            [load_element_test(f, mapping) for f in held_f])


def run_element(args) -> int:
    from models.identification.element_fit import ElementFit
    from rig.params_file import write_params

    import sys

    train_f, held_f, train, held = load_element_split(args)

    def progress(msg):
        print(f"\r{msg:70s}", end="", file=sys.stderr, flush=True)

    fit = ElementFit(args.model, progress=None if args.json else progress).fit(train)
    if not args.json:
        print("\r" + " " * 72 + "\r", end="", file=sys.stderr)
    held_scores = {t.name: fit.score(t) for t in held}
    result = {"level": "element", "model": args.model, "params": fit.params(), "nrmse_train": fit.nrmse_train_,
              "nrmse_held_out": held_scores, "train_files": [str(f) for f in train_f],
              "held_out_files": [str(f) for f in held_f],
              "note": "NRMSE = RMSE of the force over its standard deviation, after a 15 % burn-in per test"}
    if args.output:
        write_params(args.output, level="element", model=args.model, payload={"damper": fit.params()}, report=result)
        result["output"] = str(args.output)
    if args.json:
        print(json.dumps(result, default=float))
        return 0
    print(f"rig fit: {args.model} element, {len(train)} training and {len(held)} held-out bench tests")
    for k, v in fit.params().items():
        print(f"  {k:20s} {v:12.5g}" if isinstance(v, float) else f"  {k:20s} {v}")
    for name, scores in (("training", fit.nrmse_train_), ("held out", held_scores)):
        for k, v in scores.items():
            print(f"  NRMSE {name:9s} {k:18s} {v:.4f}")
    if "output" in result:
        print(f"  parameters written to {result['output']}")
    return 0
