"""The element-level branch of ``rig fit``: a damper model fitted to bench tests (force from motion)."""

from __future__ import annotations

import json

def run_element(args, data, split) -> int:
    from models.identification.element_fit import ElementFit
    from rig.bench_params import bench_payload
    from rig.importing.command_unit import rows_in, shared_command_unit
    from rig.params_file import write_params

    from rig.commands.measured_args import force_floor
    from rig.progress import ProgressLine

    train, held = split.train, split.held
    with ProgressLine(not args.json) as line:
        fit = ElementFit(args.model, progress=line.say).fit(train)
    held_scores = {t.name: fit.score(t) for t in held}
    floor = force_floor(data, train + held)
    command = shared_command_unit(train + held)
    table = rows_in(fit.model_.rows(), command)  # per volt when the command was a voltage
    result = {"level": "element", "model": args.model, "params": fit.params(), "table": table,
              "command_unit": command, "nrmse_train": fit.nrmse_train_,
              "nrmse_held_out": held_scores, "split": split.to_dict(), "force_floor": floor,
              "note": "NRMSE = RMSE of the force over its standard deviation, after a 15 % burn-in per test"}
    if args.output:
        write_params(args.output, level="element", model=args.model, payload=bench_payload(fit.model_, command),
                     report=result, force=args.force)
        result["output"] = str(args.output)
    if args.json:
        print(json.dumps(result, default=float))
        return 0
    print(f"rig fit: {args.model} element, {len(train)} training and {len(held)} held-out bench tests "
          f"(command in {command})")
    units = {r["name"]: r["unit"] for r in table}
    for k, v in fit.params().items():
        print(f"  {k:20s} {v:12.5g}  {units.get(k, '')}" if isinstance(v, float) else f"  {k:20s} {v}")
    for name, scores in (("training", fit.nrmse_train_), ("held out", held_scores)):
        for k, v in scores.items():
            print(f"  NRMSE {name:9s} {k:18s} {v:.4f}")
    print(f"  force sensor floor {floor['floor']:.3g} N ({floor['method']}): NRMSE {floor['nrmse_floor']:.4f} is the "
          f"best a perfect model could reach (a lower bound if the force was filtered before it was saved)")
    if "output" in result:
        print(f"  parameters written to {result['output']}")
    return 0
