"""``rotor-twin convert``: an OpenFAST output or a TurbSim file as a rosbag2 bag for replay_node."""
import json
import sys
from pathlib import Path

from .config import ConfigError, load_model

__all__ = ["register", "cmd_convert"]


def cmd_convert(args):
    from .outputs import OutputError
    from .toolchain import is_toolchain_file, read_toolchain_file
    from .toolchain.bag import TOPICS, write_bag
    if not is_toolchain_file(args.input):
        raise ConfigError(f"{args.input}: convert reads an OpenFAST output (.out, .outb) or a TurbSim file (.bts)")
    out = Path(args.out)
    if out.exists():
        raise OutputError(f"--out: {out} exists; give a new bag directory or .mcap file")
    if out.suffix and out.suffix.lower() != ".mcap":
        raise OutputError(f"--out: {out}: a bag directory (no suffix) or a .mcap file")
    radius = None
    if args.bts_wind == "rotor":
        spec = load_model(args.model)
        if spec.driveline is None:
            raise ConfigError(f"{args.model}: has no driveline section, which gives the rotor radius")
        radius = spec.driveline.aero.radius_m
    series = read_toolchain_file(args.input, args.bts_wind, radius)
    counts = write_bag(series, out)
    info = {"input": str(args.input), "kind": series.kind, "out": str(out), "duration_s": series.duration_s,
            "rows": int(series.times_ns.size), "topics": counts,
            "first_time_s": series.t0_s, "description": series.description}
    if args.json:
        json.dump(info, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return
    print(f"wrote {out}: {info['rows']} rows over {series.duration_s:g} s of {args.input} ({series.kind}), "
          + ", ".join(f"{t} ({n})" for t, n in counts.items()))
    if TOPICS["shaft_speed_rad_s"] in counts:
        print(f"replay into a twin in follow mode: replay_node --ros-args -p bag:={out} -p rate:=0.0 "
              f"-p topics:=\"[/shaft_speed]\"")
    elif TOPICS["wind_m_s"] in counts:
        print(f"replay into a twin in plant mode: replay_node --ros-args -p bag:={out} -p rate:=0.0 "
              f"-p topics:=\"[/wind_speed]\"")


def register(sub):
    """Add the convert subcommand to the rotor-twin parser."""
    from .resources import default_model_path
    p = sub.add_parser("convert", help="an OpenFAST output (.out, .outb) or a TurbSim file (.bts) as a rosbag2 bag "
                                       "for replay_node (SI topics: /shaft_speed, /wind_speed, commands)")
    p.add_argument("input", help="OpenFAST .out (text) or .outb (binary) output, or TurbSim .bts")
    p.add_argument("--out", required=True, help="the bag to write: a new directory, or a file ending in .mcap")
    p.add_argument("--bts-wind", choices=("hub", "rotor"), default="hub",
                   help="TurbSim: the wind at the hub point, or the mean over the rotor disk (default hub)")
    p.add_argument("--model", default=str(default_model_path()),
                   help="model file giving the rotor radius for --bts-wind rotor (default: the 10 MW turbine)")
    p.add_argument("--json", action="store_true", help="what was written, as JSON")
    p.set_defaults(func=cmd_convert)
