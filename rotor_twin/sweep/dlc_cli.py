"""``rotor-twin sweep --dlc FILE``: run a fatigue DLC table on Dask and write its lifetime outputs."""
import dataclasses
import json
import sys

from ..config.dlc import load_dlc

__all__ = ["cmd_dlc"]


def cmd_dlc(args, spec):
    """Run the table ``args.dlc`` on the model ``spec`` (the sweep's execution options apply)."""
    from ..progress import Progress
    from .cases import SweepSettings
    from .dlc import dlc_cases, dlc_lifetime, dlc_spectra, dlc_weights
    from .dlc_report import write_dlc_outputs
    from .run import run_sweep
    dlc = load_dlc(args.dlc)
    cases = dlc_cases(dlc, spec, args.base_seed)
    settings = SweepSettings(spec=spec, method=args.method, dof=args.dof, dt_s=args.dt,
                             turbulence_class=dlc.turbulence_class, hub_height_m=args.hub_height)
    with Progress(len(cases), f"DLC set {len(cases)} runs") as bar:
        results, info = run_sweep(settings, cases, workers=args.workers, scheduler=args.scheduler,
                                  progress=lambda done, result: bar.update(done))
    weights, _ = dlc_weights(dlc, results)
    life = dlc_lifetime(results, dlc, spec)
    spectra = dlc_spectra(results, dlc)
    meta = {"model": str(args.model), "dlc": str(args.dlc), "method": args.method, "dof": args.dof, "dt_s": args.dt,
            "turbulence_class": dlc.turbulence_class, "hub_height_m": args.hub_height, "years": dlc.years,
            "wind_distribution": dataclasses.asdict(dlc.wind),
            "base_seed": args.base_seed, "title": spec.name}
    doc = write_dlc_outputs(results, weights, life, spectra, meta, info, args.out)
    if args.json:
        json.dump(doc, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return
    print(f"{len(cases)} runs of {len(dlc.cases)} DLC cases on {info['engine']} in {info['wall_s']:.1f} s; wrote "
          f"{args.out}/cases.parquet, lifetime.parquet, load_duration.parquet, range_mean.parquet, dlc.json, "
          f"load_duration.png, range_mean.png, del_by_group.png")
    print(f"lifetime DEL over {dlc.years:g} years at f_eq = {life['f_eq_hz']:g} Hz [kN]:")
    groups = life["groups"]
    print(f"  {'bearing.axis':<16}" + "".join(f"{'DLC ' + g:>12}" for g in groups) + f"{'total':>12}")
    for b in life["bearings"]:
        for ax in ("fx", "fy"):
            vals = [b[ax]["groups"][g]["del_n"] / 1e3 for g in groups] + [b[ax]["total"]["del_n"] / 1e3]
            print(f"  {b['name'] + '.' + ax:<16}" + "".join(f"{v:12.2f}" for v in vals))
