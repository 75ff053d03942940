"""Checkpoints of a study run: one NetCDF file per finished chunk under ``OUT.nc.parts/`` with a
manifest, each written to a temporary name and renamed, so a run killed at any instant (SIGKILL
included) leaves only whole parts; ``--resume`` recomputes the chunks that are missing. The final
file is assembled from the parts lazily (one part in memory at a time) and written atomically."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import xarray as xr

_FORMAT = 1


def _atomic_write_text(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def study_fingerprint(spec_text: str, n_configs: int, seed: int, chunk_size: int) -> str:
    """What a resumed run must share with the interrupted one: the study, its size, seed and chunking."""
    key = json.dumps({"study": spec_text, "n": n_configs, "seed": seed, "chunk": chunk_size}, sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()


class PartStore:
    """The parts folder of ``output`` (``OUT.nc.parts``) and its manifest."""

    def __init__(self, output: str | os.PathLike, fingerprint: str, n_chunks: int, *, resume: bool):
        self.output = Path(output)
        self.folder = self.output.with_name(self.output.name + ".parts")
        self.manifest_path = self.folder / "manifest.json"
        self.fingerprint, self.n_chunks = fingerprint, n_chunks
        if self.folder.exists():
            if not resume:
                raise FileExistsError(f"{self.folder} holds the parts of an interrupted run: add --resume to "
                                      "continue it, or delete the folder to start again")
            manifest = json.loads(self.manifest_path.read_text(encoding="utf-8"))
            if manifest.get("fingerprint") != fingerprint or manifest.get("n_chunks") != n_chunks:
                raise ValueError(f"{self.folder} belongs to another study, size, seed or chunk size: "
                                 "--resume needs the same study file and settings (or delete the folder)")
            self.parts = {int(k): v for k, v in manifest["parts"].items() if (self.folder / v).is_file()}
        else:
            self.folder.mkdir(parents=True)
            self.parts = {}
            self._write_manifest()

    def _write_manifest(self) -> None:
        _atomic_write_text(self.manifest_path, json.dumps(
            {"format": _FORMAT, "fingerprint": self.fingerprint, "n_chunks": self.n_chunks,
             "parts": {str(k): v for k, v in sorted(self.parts.items())}}, indent=1))

    def missing(self) -> list[int]:
        """The chunks without a finished part."""
        return [k for k in range(self.n_chunks) if k not in self.parts]

    def write(self, chunk: int, ds: xr.Dataset) -> None:
        """Store a finished chunk, then record it in the manifest."""
        name = f"part_{chunk:06d}.nc"
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=self.folder)
        os.close(fd)
        try:
            ds.to_netcdf(tmp, engine="netcdf4")
            os.replace(tmp, self.folder / name)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        self.parts[chunk] = name
        self._write_manifest()

    def open(self) -> xr.Dataset:
        """All parts, in chunk order, as one lazy Dataset along config."""
        if self.missing():
            raise RuntimeError(f"chunks {self.missing()[:10]} have no part yet")
        paths = [self.folder / self.parts[k] for k in range(self.n_chunks)]
        return xr.open_mfdataset(paths, combine="nested", concat_dim="config", data_vars="minimal",
                                 coords="minimal", compat="override", join="override", engine="netcdf4")

    def remove(self) -> None:
        shutil.rmtree(self.folder)
