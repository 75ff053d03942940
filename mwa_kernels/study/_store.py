"""Checkpoints of a study run: one NetCDF file per finished chunk under ``OUT.nc.parts/`` with a
manifest, each written to a temporary name and renamed, so a run killed at any instant (SIGKILL
included) leaves only whole parts; ``--resume`` recomputes the chunks that are missing. The final
file is assembled by appending one part after another (one part in memory at a time) and renamed
into place when whole."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import xarray as xr

from ..io import append_dataset, atomic_output, write_dataset

_FORMAT = 1


def _atomic_write_text(path: Path, text: str) -> None:
    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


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
        write_dataset(ds, self.folder / name, compression=1)  # atomic: a part is whole or absent
        self.parts[chunk] = name
        self._write_manifest()

    def assemble(self, transform) -> Path:
        """Write the output file from the parts in chunk order, one part in memory at a time:
        ``transform(k, part)`` gives what part k contributes (labels added); the first creates the
        file, the others are appended along config; renamed into place when whole."""
        if self.missing():
            raise RuntimeError(f"chunks {self.missing()[:10]} have no part yet")
        with atomic_output(self.output) as tmp:
            for k in range(self.n_chunks):
                with xr.open_dataset(self.folder / self.parts[k], engine="netcdf4") as part:
                    piece = transform(k, part.load())
                if k == 0:
                    write_dataset(piece, tmp, unlimited="config", atomic=False)
                else:
                    append_dataset(piece, tmp, "config")
        return self.output

    def remove(self) -> None:
        shutil.rmtree(self.folder)
