"""Sweep tables: the DataFrame of :func:`lagrange_gen.sweeps.sweep.sweep`, written and read as CSV, Parquet or NetCDF.

One row per case: ``case``, the parameters, ``seed``, the metrics, ``status`` (``"ok"`` or
``"error"``), ``error`` (the message) and ``elapsed``.  :func:`save_table` writes through the
guard of every output file (:func:`lagrange_gen.common.safe_write.write_atomic`: a temporary file renamed
into place, the umask's mode); :func:`load_table` reads each format back; :func:`to_xarray` makes
a gridded :class:`xarray.Dataset`.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Iterable, Sequence

from lagrange_gen.common.errors import LagrangeGenError

__all__ = ["SweepError", "STATUS_OK", "STATUS_ERROR", "save_table", "load_table", "to_xarray", "csv_text"]

STATUS_OK = "ok"
STATUS_ERROR = "error"
_TAIL = ("status", "error", "elapsed")


class SweepError(LagrangeGenError, ValueError):
    """A sweep cannot be set up (bad grid, cases, seeds, output file...)."""


def _message(exc: BaseException) -> str:
    msg = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def _frame(records: Iterable[dict], param_names: Sequence[str]):
    import pandas as pd

    recs = sorted(records, key=lambda r: r["case"])
    metric_names: list = []
    for r in recs:
        for k in r:
            if k not in metric_names and k not in param_names and k not in ("case", "seed", *_TAIL):
                metric_names.append(k)
    cols = ["case", *param_names, "seed", *metric_names, *_TAIL]
    df = pd.DataFrame.from_records(recs, columns=cols)
    df["seed"] = df["seed"].astype("Int64")
    df["case"] = df["case"].astype("int64")
    for m in metric_names:
        df[m] = df[m].astype(float)
    df["error"] = df["error"].fillna("").astype(str)
    df.attrs["metrics"] = list(metric_names)
    df.attrs["params"] = list(param_names)
    return df.reset_index(drop=True)


def to_xarray(df, dims: Sequence[str] | None = None):
    """An :class:`xarray.Dataset` of a sweep table, one dimension per grid axis (and ``seed``).

    ``dims`` defaults to the table's parameters (``df.attrs["params"]``), plus ``seed`` when the
    sweep had seeds; a table whose parameters do not form a grid (list or sampler cases) is indexed
    by ``case``.  Missing grid points (failed or not run) are NaN.
    """
    import xarray as xr  # noqa: F401 - a clear ImportError if absent

    params = list(df.attrs.get("params", [c for c in df.columns if c not in ("case", "seed", *_TAIL)]))
    if dims is None:
        dims = list(params)
        if df["seed"].notna().any():
            dims.append("seed")
        if not dims or df.duplicated(subset=dims).any():
            dims = ["case"]
    d = df.copy()
    if "seed" not in dims and d["seed"].isna().all():
        d = d.drop(columns="seed")
    elif "seed" in d:
        d["seed"] = d["seed"].astype("float64" if d["seed"].isna().any() else "int64")
    ds = d.set_index(list(dims)).to_xarray()
    ds.attrs["lagrange_gen_sweep"] = json.dumps({"columns": list(df.columns), "params": params,
                                                 "metrics": list(df.attrs.get("metrics", []))})
    return ds


def save_table(df, out: str | os.PathLike) -> Path:
    """Write a sweep table to ``out`` (``.parquet``, ``.nc`` or ``.csv``) atomically (temporary file, then rename).

    The file follows the umask (:func:`lagrange_gen.common.safe_write.write_atomic`).  A CSV file starts
    with one comment line ``# lagrange_gen_sweep {...}`` naming the parameters and metrics.
    """
    from lagrange_gen.common.safe_write import write_atomic

    p = Path(out)
    kind = _kind(p)
    _need_writer(p, kind)

    def write(tmp: Path) -> None:
        if kind == "parquet":
            d = df.copy()
            d.attrs = {}
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(d, preserve_index=False)
            table = table.replace_schema_metadata({**(table.schema.metadata or {}), b"lagrange_gen_sweep": _meta(df).encode()})
            pq.write_table(table, tmp)
        elif kind == "netcdf":
            to_xarray(df).to_netcdf(tmp)
        else:
            tmp.write_text(csv_text(df), encoding="utf-8")

    return write_atomic(p, write)


def _meta(df) -> str:
    return json.dumps({"params": list(df.attrs.get("params", [])), "metrics": list(df.attrs.get("metrics", [])),
                       "columns": list(df.columns)})


def csv_text(df) -> str:
    """A sweep table as CSV text (a ``# lagrange_gen_sweep`` comment line first), as :func:`load_table` reads it."""
    d = df.copy()
    d.attrs = {}
    return f"# lagrange_gen_sweep {_meta(df)}\n" + d.to_csv(index=False)  # floats as repr: exact, and 0.0 stays a float


def _kind(p: Path) -> str:
    from lagrange_gen.common.safe_write import TABLE_SUFFIXES

    kind = TABLE_SUFFIXES.get(p.suffix.lower())
    if kind is None:
        raise SweepError(f"out={str(p)!r}: the sweep table is written as CSV (.csv), Parquet (.parquet) or NetCDF "
                         f"(.nc); give a file name with one of those extensions")
    return kind


def _need_writer(p: Path, kind: str) -> None:
    from lagrange_gen.common.safe_write import EXTRA, missing_writer

    lack = missing_writer(kind)
    if lack is not None:
        raise SweepError(f"out={str(p)!r}: writing {kind} needs the package {lack}, which is not installed: "
                         f"pip install 'lagrange_gen[{EXTRA}]' (or pip install {lack}), or give a .csv file")


def load_table(path: str | os.PathLike):
    """Read a table written by :func:`save_table` back into the DataFrame :func:`sweep` returns."""
    import pandas as pd

    p = Path(path)
    kind = _kind(p)
    if not p.is_file():
        raise SweepError(f"sweep table {str(p)!r} does not exist")
    _need_writer(p, kind)
    try:
        if kind == "csv":
            with p.open(encoding="utf-8") as fh:
                first = fh.readline()
            if not first.startswith("# lagrange_gen_sweep "):
                raise SweepError(f"{p} is not a sweep table (no '# lagrange_gen_sweep' first line)")
            meta = json.loads(first.split(" ", 2)[2])
            df = pd.read_csv(p, skiprows=1, keep_default_na=False, na_values=[""])
            cols = list(df.columns)
            if "error" in df:
                df["error"] = df["error"].astype(object).where(df["error"].notna(), "")
            df = df.astype(object).where(df.notna(), None)
        elif kind == "parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(p)
            meta = json.loads((table.schema.metadata or {}).get(b"lagrange_gen_sweep", b"{}"))
            df = table.to_pandas()
            cols = list(df.columns)
        else:
            import xarray as xr

            with xr.open_dataset(p) as ds:
                meta = json.loads(ds.attrs.get("lagrange_gen_sweep", "{}"))
                df = ds.load().to_dataframe().reset_index()
            df = df[df["case"].notna()] if "case" in df else df
            cols = meta.get("columns", list(df.columns))
            if "seed" not in df:
                df["seed"] = pd.NA
            df = df[cols]
    except (OSError, ValueError, KeyError) as exc:
        raise SweepError(f"cannot read the sweep table {p}: {_message(exc)}") from None
    missing = [c for c in ("case", "seed", *_TAIL) if c not in cols]
    if missing:
        raise SweepError(f"{p} is not a sweep table (no column {', '.join(missing)})")
    params = meta.get("params", [c for c in cols if c not in ("case", "seed", *_TAIL)])
    return _frame(df.to_dict("records"), params)
