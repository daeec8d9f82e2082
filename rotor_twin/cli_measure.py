"""``rotor-twin simulate ... --sensors [FILE]``: a truth run written as measurements (issue 17, item 3)."""
import json
import sys

from .config import ConfigError
from .config.sensor_file import load_sensors

__all__ = ["cmd_measure", "load_sensors"]


def cmd_measure(args, spec, wind, t_end):
    """Run the truth model with sensors and write the bag given by ``--out`` (.mcap or a directory)."""
    from pathlib import Path

    from .config.faults import load_faults
    from .driveline import simulate_driveline
    from .sim.measure import measure
    from .sim.measure_bag import MeasureBag
    if not args.out:
        raise ConfigError("--sensors: give --out run.mcap (or a bag directory) for the measurements")
    out = Path(args.out)
    if out.suffix.lower() not in (".mcap", "") or out.exists():
        raise ConfigError(f"--out: with --sensors, a new .mcap file or bag directory; got {out}"
                          f"{' (it exists)' if out.exists() else ''}")
    sensors = load_sensors(args.sensors, spec)
    faults = load_faults(args.faults, spec) if args.faults else ()
    dl = simulate_driveline(spec, wind, args.dt, t_end)
    bag = MeasureBag(str(out), sensors, [b.name for b in spec.bearings], [e.name for e in spec.excitation])
    try:
        info = measure(spec, args.method, args.dof, dl, sensors, bag, noise_seed=args.noise_seed, faults=faults,
                       decimate=args.decimate)
    finally:
        bag.close()
    info.update({"out": str(out), "messages": bag.messages, "sensors": [s.name for s in sensors],
                 "faults": [f.__dict__ for f in faults], "method": args.method, "dof": args.dof})
    if args.json:
        json.dump(info, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(f"wrote {out}: {bag.messages} messages, {info['steps']} steps, samples "
              + ", ".join(f"{n} {c}" for n, c in zip(info["sensors"], info["samples"])))
