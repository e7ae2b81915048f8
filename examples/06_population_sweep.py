"""Tutorial 6: run a population sweep on a local Dask cluster
(docs/tutorials/06-population-sweep.md).

problems/sweeps/tutorial.toml: six sampled amputees (the mid person's
proportions scaled to a sampled mass and leg length) with two prosthesis
masses; for each, the prosthetic gain that makes the inter-leg angles symmetric.
The points run in batches on a LocalCluster of two worker processes (all sockets
on 127.0.0.1); each finished batch is a Parquet file, so a second run resumes.

    python examples/06_population_sweep.py [--out DIR] [--quick]

--quick runs the first four points only (the first point's gain is the number
the page quotes, the same in both modes).
"""

import argparse
import dataclasses
import tempfile
from pathlib import Path

import gaitopt
from gaitopt.batch.dataset import read_dataset
from gaitopt.batch.sweeps import dask_client
from gaitopt.model.shipped import problem


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "gaitopt-tutorial"),
                        help="folder for the dataset (default: gaitopt-tutorial in the temporary folder; "
                        "`make examples` writes results/examples)")
    parser.add_argument("--quick", action="store_true", help="the first four points only")
    args = parser.parse_args(argv)

    sweep = gaitopt.load_sweep(problem("sweeps/tutorial"))
    if args.quick:
        sweep = dataclasses.replace(sweep, points=sweep.points[:4])
    out = Path(args.out) / "06_population"
    print(f"{sweep.name}: {len(sweep.points)} points, task {sweep.task.value}, batches of {sweep.batch_size}")

    with dask_client(workers=2) as client:
        report = gaitopt.run_sweep(sweep, out, client=client,
                           progress=lambda done, failed, total: print(f"  {done}/{total} done, {failed} failed"))
    print(f"computed {report.computed}, already there {report.skipped}, failed {report.failed}, "
          f"{report.seconds:.1f} s")

    rows = {row["key"]: row for row in read_dataset(out)}
    for point in sweep.points:
        row = rows[point.key]
        person = point.raw["person"]
        gain = row.get("optimal.legs.prosthetic.foot.gain")
        print(f"  {person['mass']:5.1f} kg, leg {person['leg_length']:.3f} m, prosthesis "
              f"{point.values['legs.prosthetic.prosthesis_mass']:.1f} kg: {row['status']}, gain {gain:.4f} m, "
              f"stable {row.get('stable')}, walked {row.get('walked')}")
    first = rows[sweep.points[0].key]
    print(f"first_point_gain_m = {first['optimal.legs.prosthetic.foot.gain']:.5f}")


if __name__ == "__main__":
    main()
