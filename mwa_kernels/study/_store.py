"""Checkpoints of a study run: one NetCDF file per finished chunk under ``OUT.nc.parts/`` with a
manifest, each written to a temporary name and renamed, so a run killed at any instant (SIGKILL
included) leaves only whole parts; a resume verifies the parts it finds and recomputes the
chunks that are missing or damaged. A part holds its rows of the final file as that file stores them;
the final file is assembled by copying one part after another into it (one part in memory at a time)
and renamed into place when whole.

A resume must be the same computation: the study's text, the contents of every file it names (its
measured profiles), its size and seed, the package version, git commit, precision and arch
(``fingerprint_attrs``, stored in the final file's attributes), and for the parts the chunking too.
A parts folder without a finished part (a run that failed or was stopped before its first chunk
finished) holds nothing to resume: the run that made it removes it, and one that finds it starts
clean. (``OUT.nc.lock``, study/_lock.py, keeps a second run off the output.)"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
from collections.abc import Mapping
from pathlib import Path

import xarray as xr

from .._errors import InputError
from ..io import append_file, atomic_output, no_space, read_dataset, string_widths, write_dataset
from ..io import file_sha256 as _file_sha256

# the library's own names of run_study_to_file's arguments in the messages; the command line passes its flags
_NAMES = {"output": "output", "resume": "resume=True"}

_FORMAT = 3  # 3: the parts hold their configurations labelled (the final file's rows), with their text widths
#: zlib level of the parts and the final file: a study's file is ~100 kB per configuration before compression,
#: and level 1 compresses it at twice level 4's speed to a file ~30 % larger (the NaN and zero entries, most of
#: it, compress alike at any level)
_LEVEL = 1
_PART_ATTR = "part_fingerprint"  # each part's own copy of the manifest's fingerprint
FINGERPRINT, FINGERPRINT_ITEMS = "study_fingerprint", "study_fingerprint_items"  # the result's attributes


def _atomic_write_text(path: Path, text: str) -> None:
    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


def _digest(items: dict) -> str:
    return hashlib.sha256(json.dumps(items, sort_keys=True).encode()).hexdigest()


def git_output(*args: str) -> str | None:
    """The output of ``git args`` in the package's folder (stripped), or None where git or a checkout is not
    there: the provenance's commit and state (study/_run.py) and the fingerprint's commit."""
    try:
        run = subprocess.run(["git", *args], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return run.stdout.strip() if run.returncode == 0 else None


def _git_commit() -> str:
    """The package checkout's commit, as the provenance records it ("unknown" outside a git checkout)."""
    return git_output("rev-parse", "HEAD") or "unknown"


def runtime_settings(arch: str | None = None) -> tuple[str, str]:
    """(arch, precision) the chunks run with: the running runtime's, else those ``ensure_runtime``
    would choose (the argument, MWA_ARCH, MWA_PRECISION), without starting Taichi here (the chunks
    may run in worker processes)."""
    from .._runtime import _VALID_ARCHS, _VALID_PRECISIONS, _resolve, runtime_info

    info = runtime_info()
    if info is not None:
        return (arch or info.arch).lower(), info.precision
    return (
        _resolve(arch, "MWA_ARCH", "cpu", _VALID_ARCHS, "arch"),
        _resolve(None, "MWA_PRECISION", "f64", _VALID_PRECISIONS, "precision"),
    )


def fingerprint_attrs(
    spec_text: str, n_configs: int, seed: int, arch: str | None = None, files: tuple[str, ...] = ()
) -> dict[str, str]:
    """The result's fingerprint as dataset attributes: ``study_fingerprint`` (a sha256) of
    ``study_fingerprint_items`` (JSON: the study text's sha256, the sha256 of each file of ``files``
    (the measured profiles the study names, StudySpec.files), the size, seed, package version, git
    commit, precision and arch), so that a refusal can say what differs; and the precision and arch
    on their own (``precision``: f64 or f32, MWA_PRECISION; ``arch``), for whoever reads the result."""
    from .._version import __version__

    arch_name, precision = runtime_settings(arch)
    items = {
        "study_sha256": hashlib.sha256(spec_text.encode()).hexdigest(),
        "configurations": n_configs,
        "seed": seed,
        "package_version": __version__,
        "git_commit": _git_commit(),
        "precision": precision,
        "arch": arch_name,
    }
    if files:  # a study without files keeps the fingerprint it had before files were recorded
        items["files"] = {}
        for path in files:
            try:
                items["files"][path] = _file_sha256(Path(path))
            except OSError as exc:
                raise InputError(f"{path}: a file the study names cannot be read ({exc.strerror or exc})") from None
    return {
        FINGERPRINT: _digest(items),
        FINGERPRINT_ITEMS: json.dumps(items, sort_keys=True),
        "precision": precision,
        "arch": arch_name,
    }


def _file_differences(mine: dict, theirs) -> list[str]:
    """The files whose contents differ between two fingerprints' ``files`` items (path -> sha256)."""
    theirs = theirs if isinstance(theirs, dict) else {}
    found = [f"the contents of {path}" for path in sorted(mine) if path in theirs and theirs[path] != mine[path]]
    found += [f"{path} is read here, not there" for path in sorted(mine) if path not in theirs]
    found += [f"{path} was read there, not here" for path in sorted(theirs) if path not in mine]
    return found


def _differences(mine: dict, theirs) -> str:
    """What differs between two fingerprints' items, for a one-line refusal."""
    if isinstance(theirs, str):
        try:
            theirs = json.loads(theirs)
        except ValueError:
            theirs = None
    if not isinstance(theirs, dict):
        return "its settings are not recorded"
    found = []
    for key in sorted(set(mine) | {"files"} & set(theirs)):
        value = mine.get(key)
        if theirs.get(key) == value:
            continue
        if key == "files":
            found += _file_differences(value or {}, theirs.get(key))
        elif key == "study_sha256":
            found.append("the study file's text")
        else:
            found.append(f"{key} {theirs.get(key)!r} there, {value!r} here")
    return "differs: " + "; ".join(found) if found else "its fingerprint differs"


def check_finished(output: Path, attrs: dict, names: Mapping[str, str] | None = None) -> None:
    """A ValueError unless ``output``, a finished file that a resume found, is the result of the
    same computation (its ``study_fingerprint`` attribute equals ``attrs``'); ``names`` gives the
    caller's name of ``output`` and ``resume`` in the messages (the command line's ``{"output": "-o",
    "resume": "--resume"}``; None: the library's, ``output`` and ``resume=True``)."""
    import netCDF4

    name = _NAMES | dict(names or {})

    try:
        with netCDF4.Dataset(output) as nc:
            theirs = {key: nc.getncattr(key) for key in (FINGERPRINT, FINGERPRINT_ITEMS) if key in nc.ncattrs()}
    except OSError as exc:
        raise InputError(
            f"{name['output']} {output}: {name['resume']} found a file that cannot be read ({exc}): "
            "delete it to run this study"
        ) from None
    if theirs.get(FINGERPRINT) == attrs[FINGERPRINT]:
        return
    what = (
        _differences(json.loads(attrs[FINGERPRINT_ITEMS]), theirs.get(FINGERPRINT_ITEMS))
        if FINGERPRINT in theirs
        else "it has no study fingerprint: another program's or an older mwa's"
    )
    raise InputError(
        f"{name['output']} {output}: {name['resume']} found the finished result of another study or settings "
        f"({what}): choose another {name['output']}, or delete the file to run this study"
    )


def _part_name(chunk: int) -> str:
    return f"part_{chunk:06d}.nc"


class PartStore:
    """The parts folder of ``output`` (``OUT.nc.parts``) and its manifest. ``attrs``: the result's
    fingerprint (``fingerprint_attrs``), to which the parts add ``chunk_size`` and the number of
    chunks; ``members``: the study indices of the configurations each chunk's part holds (its rows of
    the final file, the invalid configurations among them included).

    Without ``resume`` an existing folder is an error. With it, a manifest of another fingerprint is
    refused (saying what differs), and every part found is verified (``_verify``): a damaged one is
    removed, to be recomputed; a missing or unreadable manifest is rebuilt from the parts that verify.
    ``notes`` says what was repaired. The folder is made by ``create``, when the first chunk is about
    to run, so that a run that fails before leaves nothing; one that fails before its first chunk
    finished removes it (``discard_if_empty``), and a folder found without a finished part (that run
    killed) is removed, saying so: there is nothing in it to resume, and it would block every later run
    to this output, the corrected study's included. ``names``: the caller's name of ``resume`` in the
    messages, as for ``check_finished``."""

    def __init__(
        self,
        output: str | os.PathLike,
        attrs: dict,
        chunk_size: int,
        members: list[list[int]],
        *,
        resume: bool,
        names: Mapping[str, str] | None = None,
    ):
        self.resume_name = (_NAMES | dict(names or {}))["resume"]
        self.output = Path(output)
        self.folder = self.output.with_name(self.output.name + ".parts")
        self.manifest_path = self.folder / "manifest.json"
        self.members, self.n_chunks = members, len(members)
        self.items = {
            **json.loads(attrs[FINGERPRINT_ITEMS]),
            "chunk_size": chunk_size,
            "chunks": self.n_chunks,
            "part_format": _FORMAT,  # parts of another layout are another computation's
        }
        self.fingerprint = _digest(self.items)
        # chunk -> {"file": name, "sha256": of the file, "widths": {text variable: width [bytes]}}
        self.parts: dict[int, dict] = {}
        self.notes: list[str] = []
        if self._holds_no_part():
            shutil.rmtree(self.folder)
            self.notes.append(
                f"{self.folder} held no finished chunk (a run that stopped before its first chunk finished): "
                "removed, starting clean"
            )
        if self.folder.exists():
            if not resume:
                raise FileExistsError(
                    f"{self.folder} holds the parts of an interrupted run: add {self.resume_name} to "
                    "continue it, or delete the folder to start again"
                )
            if not self.folder.is_dir():
                raise InputError(f"{self.folder} is not a folder: delete it to run this study")
            self._resume()

    def _holds_no_part(self) -> bool:
        """True when the folder exists and holds only what a run writes before its first part: the
        manifest and temporary files (anything else, a part or not, is left to the checks)."""
        if not self.folder.is_dir():
            return False
        return all(
            p.name == self.manifest_path.name or (p.name.startswith(".") and p.name.endswith(".tmp"))
            for p in self.folder.iterdir()
        )

    def discard_if_empty(self) -> None:
        """Remove the folder if no chunk has finished (this run's or an earlier one's): what a run that
        failed before its first chunk leaves would only block the next run."""
        if not self.parts and self._holds_no_part():
            shutil.rmtree(self.folder)

    def _read_manifest(self) -> tuple[dict[int, dict[str, str]], str | None]:
        """(recorded parts, None), or ({}, what is wrong with the manifest); another fingerprint is an error."""
        try:
            data = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return {}, "is missing"
        except (OSError, ValueError) as exc:  # ValueError: not JSON (a truncated file), not UTF-8
            return {}, f"cannot be read ({type(exc).__name__})"
        if not isinstance(data, dict) or not isinstance(data.get("fingerprint"), str):
            return {}, "is malformed"
        if data["fingerprint"] != self.fingerprint:
            raise InputError(
                f"{self.folder} belongs to another study or settings ({_differences(self.items, data.get('items'))}): "
                f"{self.resume_name} needs the same study file, settings and software, or delete {self.folder} "
                "to start again"
            )
        try:
            return {
                int(k): {
                    "file": str(v["file"]),
                    "sha256": str(v["sha256"]),
                    **({"widths": {str(n): int(w) for n, w in v["widths"].items()}} if "widths" in v else {}),
                }
                for k, v in data["parts"].items()
            }, None
        except (KeyError, TypeError, ValueError, AttributeError):
            return {}, "is malformed"

    def _resume(self) -> None:
        recorded, problem = self._read_manifest()
        for tmp in self.folder.glob(".*.tmp"):  # left by a run killed mid-write; this run holds the lock
            tmp.unlink()
        for k in range(self.n_chunks):
            path = self.folder / _part_name(k)
            if not path.is_file():
                if k in recorded:
                    self.notes.append(f"{path} is listed in the manifest but missing: recomputing chunk {k}")
                continue
            reason, foreign = self._verify(k, path, recorded.get(k, {}).get("sha256"))
            if reason is None:
                self.parts[k] = {
                    "file": path.name,
                    "sha256": recorded.get(k, {}).get("sha256") or _file_sha256(path),
                    # a part found without its manifest entry: its widths from its text, read once here
                    "widths": recorded.get(k, {}).get("widths") or string_widths(read_dataset(path)),
                }
            elif foreign and problem:  # no manifest to say whose folder this is, and the parts say another's
                raise InputError(
                    f"{self.manifest_path} {problem} and {path} belongs to another study or settings: "
                    f"delete {self.folder} to start again"
                )
            else:
                self.notes.append(f"{path} is damaged ({reason}): recomputing chunk {k}")
                path.unlink()
        if problem:
            self.notes.append(
                f"{self.manifest_path} {problem}: rebuilt from the parts that verify ({len(self.parts)} "
                f"of {self.n_chunks} chunks)"
            )
        self._write_manifest()

    def _verify(self, chunk: int, path: Path, sha256: str | None) -> tuple[str | None, bool]:
        """(None, False) when ``path`` is a whole part of chunk ``chunk``, else (why not, whether it is
        another study's): its checksum (when the manifest has one), fingerprint and configurations;
        without a checksum every variable is read."""
        try:
            if sha256 is not None and _file_sha256(path) != sha256:
                return "its checksum differs from the manifest's: truncated or overwritten", False
            with xr.open_dataset(path, engine="netcdf4") as part:
                if part.attrs.get(_PART_ATTR) != self.fingerprint:
                    return "it belongs to another study or settings", True
                configs = part.config.values.tolist()
                if configs != self.members[chunk]:
                    return f"it holds configurations {configs[:5]} instead of {self.members[chunk][:5]}", False
                if sha256 is None:
                    part.load()
        except Exception as exc:  # whatever netCDF or HDF5 raise for a damaged file, it is damaged
            return f"it cannot be read: {type(exc).__name__}: {' '.join(str(exc).split())}", False
        return None, False

    def _write_manifest(self) -> None:
        _atomic_write_text(
            self.manifest_path,
            json.dumps(
                {
                    "format": _FORMAT,
                    "fingerprint": self.fingerprint,
                    "items": self.items,
                    "n_chunks": self.n_chunks,
                    "parts": {str(k): v for k, v in sorted(self.parts.items())},
                },
                indent=1,
            ),
        )

    def create(self) -> None:
        """The folder and its manifest, unless they exist."""
        if not self.manifest_path.is_file():
            self.folder.mkdir(parents=True, exist_ok=True)
            self._write_manifest()

    def missing(self) -> list[int]:
        """The chunks without a finished part."""
        return [k for k in range(self.n_chunks) if k not in self.parts]

    def write(self, chunk: int, ds: xr.Dataset) -> None:
        """Store a finished chunk, as the final file holds its configurations (labelled: ``assemble``
        copies it as it is stored), with the fingerprint; then record it, its checksum and the width
        of each text variable in the manifest."""
        self.create()
        path = self.folder / _part_name(chunk)
        write_dataset(ds.assign_attrs({_PART_ATTR: self.fingerprint}), path, compression=_LEVEL)  # whole or absent
        self.parts[chunk] = {"file": path.name, "sha256": _file_sha256(path), "widths": string_widths(ds)}
        self._write_manifest()

    def assemble(self, attrs: Mapping | None = None) -> Path:
        """Write the output file from the parts in chunk order, each read once: the first read and
        written with the width of each text variable the widest part has (recorded when each part was
        written: a file's text has a fixed width, the first part's is not the longest) and the global
        attributes ``attrs`` (the assembling run's provenance), the others' variables copied along
        config as they are stored (io.append_file: no decoding); renamed into place when whole."""
        if self.missing():
            raise RuntimeError(f"chunks {self.missing()[:10]} have no part yet")
        widths: dict[str, int] = {}
        for k in range(self.n_chunks):
            for name, width in self.parts[k]["widths"].items():
                widths[name] = max(widths.get(name, 0), width)
        with atomic_output(self.output) as tmp:
            for k in range(self.n_chunks):
                path = self.folder / self.parts[k]["file"]
                try:
                    if k == 0:
                        first = read_dataset(path)
                        first.attrs.pop(_PART_ATTR, None)
                        first.attrs.update(attrs or {})
                        write_dataset(
                            first, tmp, compression=_LEVEL, unlimited="config", atomic=False, string_widths=widths
                        )
                    else:
                        append_file(path, tmp, "config")
                except (OSError, RuntimeError, InputError) as exc:
                    if no_space(exc):
                        raise
                    # damaged since it was verified (netCDF says RuntimeError): a resume recomputes it
                    raise InputError(
                        f"{path} cannot be read ({exc}): run again with {self.resume_name} to recompute it"
                    ) from None
        return self.output

    def remove(self) -> None:
        shutil.rmtree(self.folder)
