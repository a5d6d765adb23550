"""Read wetfoam results directories from Python.

    import wetfoam
    r = wetfoam.open("results/smoke")
    r.timeseries()        # joined with each replica's grid point and parameters

Pure Python over pyarrow; pandas and polars are optional (``backend=``). The layout and
every column are described in the repository's results-schema/ (or ``wetfoam schema``).
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

__all__ = ["open", "Results", "SCHEMA_VERSION"]
__version__ = "0.1.0"

#: The results schema this package reads (the `schema_version` column of `runs`).
SCHEMA_VERSION = "4"

#: Per-replica part tables, each in a folder of `<run_id>.parquet` files.
PART_TABLES = ("timeseries", "distributions", "histograms", "snapshots", "moduli", "mechanics")

#: The axes and parameters joined onto every part table (besides `run_id`).
POINT_COLUMNS = (
    "point_id", "sweep", "replica", "seed", "phi", "kappa", "n", "eps_k", "dynamics",
    "mean_radius", "t_end", "n_min",
)

#: Columns of `runs` whose meaning differs from the table column of the same name, and the
#: name they get in a joined table (runs holds initial counts or totals at the end).
RUNS_RENAMES = {
    "n": "n_initial",
    "removed": "removed_total",
    "steps_accepted": "steps_accepted_total",
    "steps_rejected": "steps_rejected_total",
    "relax_iterations": "relax_iterations_total",
    "rearrangements": "rearrangements_total",
}

#: Units that `scaled=True` divides by a power of the mean initial radius R̄, and what they become.
LENGTH_POWERS = {"length": 1, "length²": 2, "length² / t*": 2}
SCALED_UNITS = {"length": "R̄", "length²": "R̄²", "length² / t*": "R̄² / t*"}


def open(path, backend: str = "arrow") -> "Results":  # noqa: A001 - the package's verb
    """Open a results directory; ``backend`` is "arrow" (pyarrow.Table), "pandas" or "polars"."""
    return Results(path, backend)


class Results:
    """A results directory: its runs, its part tables joined with their grid points, its fits."""

    def __init__(self, path, backend: str = "arrow"):
        self.path = Path(path)
        if backend not in ("arrow", "pandas", "polars"):
            raise ValueError(f"backend {backend!r}: expected 'arrow', 'pandas' or 'polars'")
        self.backend = backend
        runs = self.path / "runs.parquet"
        if not runs.is_file():
            raise FileNotFoundError(
                f"{runs}: not a wetfoam results directory, or no replica is complete yet"
            )
        table = pq.read_table(runs)
        found = set(pc.unique(table["schema_version"]).to_pylist()) if "schema_version" in table.column_names else {"?"}
        if found != {SCHEMA_VERSION}:
            raise ValueError(
                f"{runs}: results schema {sorted(found)}, this package reads {SCHEMA_VERSION}"
            )
        # the command line's rule: a row counts while its completion record exists
        records = self.path / "runs"
        keep = [(records / f"{i}.parquet").is_file() for i in table["run_id"].to_pylist()]
        self._runs = table.filter(pa.array(keep, pa.bool_()))

    def __repr__(self):
        return f"wetfoam.Results({str(self.path)!r}: {self._runs.num_rows} replicas)"

    def _out(self, t: pa.Table, units: dict | None = None):
        if self.backend == "pandas":
            # pandas drops Arrow field metadata: the units go to DataFrame.attrs instead
            df = t.to_pandas()
            df.attrs["units"] = units if units is not None else {f.name: _unit(f) for f in t.schema}
            return df
        if self.backend == "polars":
            import polars as pl

            return pl.from_arrow(t)
        return t

    def runs(self, done_only: bool = False):
        """The runs table: one row per complete (or failed) replica of the current plan."""
        t = self._runs
        if done_only:
            t = t.filter(pc.equal(t["status"], "done"))
        return self._out(t)

    def _part(self, name: str, scaled: bool):
        folder = self.path / name
        files = sorted(folder.glob("*.parquet")) if folder.is_dir() else []
        ids = set(self._runs["run_id"].to_pylist())
        files = [f for f in files if f.stem in ids]
        if not files:
            raise FileNotFoundError(f"{folder}: no part of a current replica (is this a {name} table?)")
        # parts of different builds may differ in a column added since or in nullability
        part = pa.concat_tables([pq.read_table(f) for f in files], promote_options="default")
        units = {f.name: _unit(f) for f in part.schema}
        cols = [c for c in POINT_COLUMNS if c in self._runs.column_names]
        point = self._runs.select(["run_id"] + cols)
        point = point.rename_columns(
            ["run_id"] + [RUNS_RENAMES.get(c, c) if c in part.column_names else c for c in cols]
        )
        # a join does not keep row order: restore the part files' order (replica, then time)
        order = "__wetfoam_row"
        part_n = part.append_column(order, pa.array(range(part.num_rows), pa.int64()))
        joined = part_n.join(point, "run_id", join_type="left outer").sort_by(order)
        joined = joined.select(part.column_names + [c for c in point.column_names if c != "run_id"])
        if scaled:
            joined = _scale(joined, units)
            units = {n: SCALED_UNITS.get(u, u) for n, u in units.items()}
        run_units = {f.name: _unit(f) for f in self._runs.schema}
        self._units = {**{RUNS_RENAMES.get(c, c) if c in part.column_names else c: run_units.get(c, "") for c in cols}, **units}
        return joined

    def timeseries(self, scaled: bool = False):
        """Every replica's time series, joined with its grid point (`point_id`, φ, κ, …)."""
        t = self._part("timeseries", scaled)
        return self._out(t, self._units)

    def distributions(self, scaled: bool = False):
        """Bubble radii at the recorded times, joined with the grid point."""
        t = self._part("distributions", scaled)
        return self._out(t, self._units)

    def histograms(self, scaled: bool = False):
        """Binned size distributions, joined with the grid point."""
        t = self._part("histograms", scaled)
        return self._out(t, self._units)

    def snapshots(self, scaled: bool = False):
        """Positions and radii at the snapshot times, joined with the grid point."""
        t = self._part("snapshots", scaled)
        return self._out(t, self._units)

    def moduli(self, scaled: bool = False):
        """G′(ω), G″(ω) of a sweep with a [mechanics] section, joined with the grid point."""
        t = self._part("moduli", scaled)
        return self._out(t, self._units)

    def mechanics(self, scaled: bool = False):
        """τ_r, G_static, … per age of a sweep with a [mechanics] section."""
        t = self._part("mechanics", scaled)
        return self._out(t, self._units)

    def fits(self, wide: bool = False):
        """fits.parquet (run `wetfoam fit DIR` first). Long: one row per quantity and grid
        point or replica, with `is_bound` true where `value` is a lower bound (a replica
        that ended first), not an estimate. Wide: one row per grid point, one column per
        quantity; lower bounds are left out there, so that no bound reads as a value."""
        f = self.path / "fits.parquet"
        if not f.is_file():
            raise FileNotFoundError(f"{f}: run `wetfoam fit {self.path}` first")
        t = pq.read_table(f)
        if "is_bound" not in t.column_names:  # fits written before the column existed
            t = t.append_column("is_bound", pc.equal(t["estimate"], "lower_bound"))
        if not wide:
            return self._out(t)
        # per grid point (run_id null), estimates only
        t = t.filter(pc.and_(pc.is_null(t["run_id"]), pc.invert(t["is_bound"])))
        keys = ["point_id", "phi", "kappa", "n", "eps_k"]
        rows: dict = {}
        quantities: list = []
        for r in t.select(keys + ["quantity", "value"]).to_pylist():
            k = tuple(r[c] for c in keys)
            rows.setdefault(k, {c: r[c] for c in keys})[r["quantity"]] = r["value"]
            if r["quantity"] not in quantities:
                quantities.append(r["quantity"])
        out = {c: [row[c] for row in rows.values()] for c in keys}
        for q in quantities:
            out[q] = [row.get(q) for row in rows.values()]
        return self._out(pa.table(out))

    def units(self, table: str) -> dict:
        # (with backend="pandas", every returned DataFrame also carries its units in
        # `df.attrs["units"]`, since pandas drops the Parquet field metadata)
        """{column: (unit, description)} of a table, from its Parquet field metadata."""
        if table in ("runs", "fits", "fits_wide", "local_slopes"):
            f = self.path / f"{table}.parquet"
        else:
            parts = sorted((self.path / table).glob("*.parquet"))
            if not parts:
                raise FileNotFoundError(f"{self.path / table}: no part files")
            f = parts[0]
        return {fld.name: (_unit(fld), _meta(fld, b"description")) for fld in pq.read_schema(f)}


def _meta(field: pa.Field, key: bytes) -> str:
    return (field.metadata or {}).get(key, b"").decode()


def _unit(field: pa.Field) -> str:
    return _meta(field, b"unit")


def _scale(t: pa.Table, units: dict) -> pa.Table:
    """Lengths (and areas) in units of the replica's mean initial radius R̄."""
    r = t["mean_radius"]
    for name, unit in units.items():
        power = LENGTH_POWERS.get(unit)
        if power is None or name not in t.column_names:
            continue
        scale = r if power == 1 else pc.multiply(r, r)
        i = t.column_names.index(name)
        col = pc.divide(pc.cast(t[name], pa.float64()), scale)
        t = t.set_column(i, pa.field(name, pa.float64(), metadata={b"unit": SCALED_UNITS[unit].encode()}), col)
    return t

