"""NetCDF export of result datasets: compressed, CF-1.8 (the file layout and attributes of
io/_cf.py), written to a temporary name and renamed, so a reader never sees half a file; read back
to an identical Dataset. ``atomic_output`` is the one way the package writes a file (datasets, tables,
figures, parameter files): it refuses a target that is not a regular file and says a full disk is one."""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
import xarray as xr

from .._errors import InputError
from .._status import Status
from ._cf import decode, encode

_ENGINE = "netcdf4"
#: Bytes and rows at most of a chunk along the unlimited dimension of an appended file (write_dataset):
#: one chunk per row would make a study's file millions of tiny chunks, each compressed, written and
#: indexed on its own.
_CHUNK_BYTES, _CHUNK_ROWS = 1 << 20, 16384


#: errno values of a write that failed for want of space: the disk, or the user's quota.
_NO_SPACE = (errno.ENOSPC, errno.EDQUOT)
_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def check_target(path: str | os.PathLike, option: str | None = None) -> None:
    """Refuse to write to ``path`` when something other than a regular file is there (a directory, a
    device such as /dev/null or /dev/full, a FIFO, a socket; a link is followed), or a regular file
    that is read-only: the rename of atomic_output would replace it with a regular file (as root, a
    system device), or an open would write into whatever it is.

    Parameters
    ----------
    path : str or os.PathLike
        the file to be written.
    option : str, optional
        the option that named it (``-o``, ``--plot``), for the message.

    Returns
    -------
    None
        nothing is there, or a writable regular file.

    Raises
    ------
    ValueError
        (InputError) naming the option, the path and what is there.
    """
    named = f"{option} {path}" if option else str(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:  # e.g. a folder above it that cannot be searched
        raise InputError(f"{named}: cannot write there ({exc.strerror or exc})") from None
    if not stat.S_ISREG(mode):
        kind = next((name for test, name in _KINDS if test(mode)), "not a regular file")
        raise InputError(f"{named}: is {kind}, not a regular file: name a file to write")
    # the rename would replace it all the same, and root may write anything: a file without a write bit
    # was made read-only on purpose, and is kept
    if not mode & 0o222 or not os.access(path, os.W_OK):
        raise InputError(f"{named}: is read-only: name another file, or make it writable")


def no_space(exc: BaseException) -> bool:
    """True when ``exc`` says a write ran out of space (ENOSPC, or the user's quota: EDQUOT).

    Parameters
    ----------
    exc : BaseException
        the exception of a write.

    Returns
    -------
    bool
        whether it is a full disk.
    """
    return isinstance(exc, OSError) and exc.errno in _NO_SPACE


@contextlib.contextmanager
def _hdf_space_errors(path: Path, needed: int) -> Iterator[None]:
    """netCDF4 reports a full disk as ``RuntimeError: NetCDF: HDF error``, without an errno: when the
    folder of ``path`` has less free space than the ``needed`` bytes (at least 1 MiB) at that point,
    that is the cause, said as an OSError(ENOSPC) naming ``path``."""
    try:
        yield
    except RuntimeError as exc:
        if "HDF error" not in str(exc):
            raise
        try:
            free = shutil.disk_usage(path.parent if str(path.parent) else ".").free
        except OSError:
            raise exc from None
        if free >= max(needed, 1 << 20):
            raise
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path)) from None


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[str]:
    """A temporary path next to ``path`` to write to; renamed to ``path`` when the block succeeds
    (an ordinary file, the umask's permissions), removed when it fails: a reader never sees half a
    file, and a run killed mid-write leaves at most a hidden ``.*.tmp``. A link at ``path`` is followed
    (its target is written); anything there but a writable regular file is refused (check_target), and
    a full disk is an OSError(ENOSPC) naming ``path``, nothing left behind.

    Parameters
    ----------
    path : str or os.PathLike
        the final path.

    Returns
    -------
    str
        the temporary path to write to (yielded).

    Raises
    ------
    ValueError
        (InputError) something other than a writable regular file at ``path``.
    OSError
        a folder that cannot be written, or no space left (errno ENOSPC, filename ``path``).
    """
    check_target(path)
    path = Path(os.path.realpath(path)) if os.path.islink(path) else Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:  # a read-only or unwritable folder: name the file meant, not the temporary one
        raise type(exc)(exc.errno, f"cannot write {path} ({exc.strerror})") from None
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private
        os.replace(tmp, path)
    except OSError as exc:
        if not no_space(exc):
            raise
        # the writer names the temporary file, if any: the user named the final one
        raise OSError(exc.errno, os.strerror(exc.errno), str(path)) from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_dataset(
    ds: xr.Dataset,
    path: str | os.PathLike,
    *,
    compression: int = 4,
    unlimited: str | None = None,
    atomic: bool = True,
    history: str | None = None,
    string_widths: Mapping[str, int] | None = None,
) -> Path:
    """Write ``ds`` to ``path`` as a CF-1.8 NetCDF-4 file (the layout of io/_cf.py: mixed-unit
    variables split by unit, text as char arrays, booleans as flagged int8; the standard attributes,
    ``Conventions``, ``source``, ``references`` and ``history`` added), zlib level ``compression`` on
    numeric variables, under a temporary name renamed at the end unless ``atomic`` is False;
    ``unlimited``: a dimension that ``append_dataset`` can extend later. ``read_dataset`` gives ``ds``
    back.

    Parameters
    ----------
    ds : xarray.Dataset
        the dataset.
    path : str or os.PathLike
        the file.
    compression : int
        zlib level of the numeric variables.
    unlimited : str, optional
        a dimension append_dataset can extend.
    atomic : bool
        write under a temporary name and rename.
    history : str, optional
        what wrote the file, for its ``history`` line after the UTC time (default: the ``mwa``
        command line, else the package function that called the writer).
    string_widths : mapping, optional
        the least width [bytes] of text variables by name, for a file that append_dataset extends
        with longer text (text is stored at a fixed width).

    Returns
    -------
    pathlib.Path
        the path written.
    """
    if not 0 <= compression <= 9:
        raise InputError(f"compression = {compression} is out of range: must be 0-9")
    path = Path(path)
    ds, encoding = encode(ds, history=history, string_widths=string_widths)
    for name, var in {**ds.data_vars, **ds.coords}.items():
        if var.dtype.kind in "fiubS" and var.ndim > 0 and compression > 0:  # S: text as padded char arrays
            encoding[name] = {**encoding.get(name, {}), "zlib": True, "complevel": compression}
    if unlimited:  # appended files: chunks of many rows (HDF5's default along an unlimited dimension is 1 row)
        for name, var in {**ds.data_vars, **ds.coords}.items():
            if unlimited in var.dims and var.dims[0] == unlimited:
                row = var.dtype.itemsize * int(np.prod(var.shape[1:], dtype=np.int64))
                rows = int(np.clip(_CHUNK_BYTES // max(row, 1), 1, _CHUNK_ROWS))
                text = (var.dtype.itemsize,) if var.dtype.kind == "S" else ()  # the char dimension
                encoding[name] = {**encoding.get(name, {}), "chunksizes": (rows, *var.shape[1:], *text)}
    unlimited_dims = [unlimited] if unlimited else None
    if not atomic:
        path.parent.mkdir(parents=True, exist_ok=True)
        with _hdf_space_errors(path, ds.nbytes):
            ds.to_netcdf(path, engine=_ENGINE, encoding=encoding, unlimited_dims=unlimited_dims)
        return path
    with atomic_output(path) as tmp, _hdf_space_errors(path, ds.nbytes):
        ds.to_netcdf(tmp, engine=_ENGINE, encoding=encoding, unlimited_dims=unlimited_dims)
    return path


def append_dataset(ds: xr.Dataset, path: str | os.PathLike, dim: str) -> None:
    """Append ``ds`` along the unlimited dimension ``dim`` of the file at ``path`` (written by
    write_dataset(..., unlimited=dim) from a dataset of the same variables), in the file's layout
    (io/_cf.py), so that reading the file gives one dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        variables matching the file's.
    path : str or os.PathLike
        the file.
    dim : str
        its unlimited dimension.

    Returns
    -------
    None
        the file is extended in place.

    Raises
    ------
    ValueError
        a variable of ``ds`` along ``dim`` that the file lacks or that does not have ``dim`` first, or
        text longer than the file's width for it (write_dataset's ``string_widths``).
    """
    import netCDF4

    encoded, _ = encode(ds, attributes=False)
    with _hdf_space_errors(Path(path), ds.nbytes), netCDF4.Dataset(path, "a") as nc:
        start, count = nc.dimensions[dim].size, ds.sizes[dim]
        for name, var in encoded.variables.items():
            if dim not in var.dims:
                continue
            if var.dims[0] != dim or name not in nc.variables:
                raise InputError(f"{path}: cannot append variable {name!r} {var.dims} along {dim!r}")
            target = nc.variables[name]
            data = np.asarray(var.values)
            if data.dtype.kind == "S":  # text: the file's char array has a fixed width
                width = target.shape[-1]
                if data.dtype.itemsize > width:
                    raise InputError(
                        f"{path}: variable {name!r} holds text of {data.dtype.itemsize} bytes, the file's is "
                        f"{width} wide: give write_dataset the string_widths of every part"
                    )
                target.set_auto_chartostring(False)
                data = data.astype(f"S{width}").view("S1").reshape(*data.shape, width)  # bytes as they are: UTF-8
            target[start : start + count, ...] = data


def append_file(source: str | os.PathLike, path: str | os.PathLike, dim: str) -> None:
    """Append the file ``source`` along the unlimited dimension ``dim`` of the file at ``path``, both
    written by write_dataset from datasets of the same variables (``path`` with ``unlimited=dim``):
    each variable along ``dim`` copied as it is stored (the file layout of io/_cf.py, no decoding),
    one assignment per variable, text padded to the width of ``path``'s. The variables of ``source``
    without ``dim`` are ``path``'s already and are not copied. Reading ``path`` then gives
    append_dataset's result for the dataset of ``source``.

    Parameters
    ----------
    source : str or os.PathLike
        the file to append.
    path : str or os.PathLike
        the file extended.
    dim : str
        its unlimited dimension.

    Returns
    -------
    None
        the file is extended in place.

    Raises
    ------
    ValueError
        a variable of ``source`` along ``dim`` that ``path`` lacks or that does not have ``dim`` first,
        or text wider than ``path``'s (write_dataset's ``string_widths``).
    """
    import netCDF4

    with netCDF4.Dataset(source) as src, _hdf_space_errors(Path(path), 0), netCDF4.Dataset(path, "a") as nc:
        src.set_auto_maskandscale(False)  # the values as stored: fill values and all
        src.set_auto_chartostring(False)
        start, count = nc.dimensions[dim].size, src.dimensions[dim].size
        for name, var in src.variables.items():
            if dim not in var.dimensions:
                continue
            if var.dimensions[0] != dim or name not in nc.variables:
                raise InputError(f"{path}: cannot append variable {name!r} {var.dimensions} along {dim!r}")
            target = nc.variables[name]
            target.set_auto_maskandscale(False)
            target.set_auto_chartostring(False)
            data = var[...]
            if data.dtype.kind == "S" and data.shape[-1] != target.shape[-1]:  # a char array: pad to the file's
                if data.shape[-1] > target.shape[-1]:
                    raise InputError(
                        f"{path}: variable {name!r} holds text of {data.shape[-1]} bytes, the file's is "
                        f"{target.shape[-1]} wide: give write_dataset the string_widths of every part"
                    )
                padded = np.zeros((*data.shape[:-1], target.shape[-1]), "S1")
                padded[..., : data.shape[-1]] = data
                data = padded
            target[start : start + count, ...] = data


def read_dataset(path: str | os.PathLike) -> xr.Dataset:
    """The dataset at ``path``, loaded into memory (the file is closed on return).

    Parameters
    ----------
    path : str or os.PathLike
        a NetCDF file.

    Returns
    -------
    xarray.Dataset
        the dataset, identical to the one written (a file of write_dataset: its layout undone, io/_cf.py).

    Raises
    ------
    ValueError
        a file that is not a readable NetCDF dataset (truncated, damaged, another format).
    FileNotFoundError
        no file at ``path``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such dataset")
    try:
        with xr.open_dataset(path, engine=_ENGINE) as ds:
            out = ds.load()
    except MemoryError:
        raise
    except Exception as exc:  # netCDF4 and HDF5 fail in many ways on a damaged file: say which file, one line
        detail = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise InputError(
            f"{path}: not a readable NetCDF dataset (truncated, damaged or another format): {detail}"
        ) from None
    return decode(out, str(path))


def dataset_summary(ds: xr.Dataset) -> str:
    """A few lines on what a result dataset holds (``mwa info``).

    Parameters
    ----------
    ds : xarray.Dataset
        a result dataset.

    Returns
    -------
    str
        the summary.
    """
    lines = [f"{ds.attrs.get('title', 'dataset')}"]
    for key in ("analysis", "design", "seed", "formulation", "package_version", "git_commit", "created"):
        if key in ds.attrs:
            lines.append(f"  {key}: {ds.attrs[key]}")
    lines.append("  dims: " + ", ".join(f"{k}={v}" for k, v in ds.sizes.items()))
    along = [k for k, c in ds.coords.items() if c.dims == ("config",) and k != "config"]
    varied = [k for k in along if len(set(ds[k].values.tolist())) > 1]
    fixed = [f"{k}={ds[k].values[0]}" for k in along if k not in varied]
    if fixed:
        lines.append("  fixed: " + ", ".join(fixed))
    for name in varied:
        c = ds[name]
        if c.dtype.kind in "fi":
            lines.append(f"  input {name} [{c.attrs.get('units', '-')}]: {float(c.min()):.4g} .. {float(c.max()):.4g}")
        else:
            lines.append(f"  input {name}: {', '.join(sorted(set(map(str, c.values))))[:80]}")
    if "status" in ds:
        status = ds.status.values
        failed = int((status != Status.CONVERGED).sum())
        lines.append(f"  configurations: {status.size}, failed: {failed}")
        if failed and "status_message" in ds:
            for message in sorted(set(np.asarray(ds.status_message.values)[status != Status.CONVERGED].astype(str))):
                lines.append(f"    {int((ds.status_message.values.astype(str) == message).sum())} x {message}")
    if "peak_amplitude" in ds and set(ds.peak_amplitude.dims) == {"config", "peak", "channel"}:  # a study's lines
        channel = "bearing_Fy" if "bearing_Fy" in ds.channel.values else str(ds.channel.values[0])
        amp = ds.peak_amplitude.sel(channel=channel).median("config")
        top = amp.fillna(0).argsort().values[::-1][:8]
        lines.append(
            f"  largest median peaks ({channel}): " + ", ".join(f"{ds.peak.values[k]} {float(amp[k]):.3g}" for k in top)
        )
    return "\n".join(lines)
