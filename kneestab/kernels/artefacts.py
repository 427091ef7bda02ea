"""The generated files, the only reader of ``generated/``: manifest check, typed metadata and
the one cached loader of the ``.casadi`` functions.

``make derive`` writes ``generated/`` (installed as ``kneestab._generated``): C sources,
``.casadi`` files, the ``.json`` metadata of every variant and kernel, and ``manifest.json``
with the SHA-256 of each. Every file is checked against the manifest when it is first read,
so an edited or truncated artefact is an ``ArtefactError``, never a wrong number.
"""
from __future__ import annotations

import hashlib
import json
import threading
from importlib import resources
from pathlib import Path

from kneestab.errors import ArtefactError


def generated_dir() -> Path:
    """Where the installed generated files are."""
    return Path(str(resources.files("kneestab._generated")))


class Artefacts:
    """The generated files, verified against ``manifest.json``.

    ``variants`` maps a variant ("hinge_mono", ...) to its metadata (the names the
    derivations own: parameters, kernel inputs and outputs, units, LaTeX); ``kernels`` the
    other kernels (the leg press) likewise; ``names`` the vocabulary the derivations write
    for the runtime (``names.json``)."""

    def __init__(self, root: Path | None = None):
        self.root = root or generated_dir()
        try:
            self.manifest = json.loads((self.root / "manifest.json").read_text())
            expected = self.manifest["artefacts"]
        except (OSError, ValueError, KeyError) as exc:
            raise ArtefactError(f"cannot read {self.root / 'manifest.json'}: {exc}; "
                                "reinstall kneestab or run `make derive`") from exc
        self._bytes: dict[str, bytes] = {}
        for name, digest in expected.items():
            try:
                data = (self.root / name).read_bytes()
            except OSError as exc:
                raise ArtefactError(f"generated file {name} is missing: {exc}") from exc
            if hashlib.sha256(data).hexdigest() != digest:
                raise ArtefactError(f"generated file {self.root / name} does not match its "
                                    "manifest hash (corrupt or edited); run `make derive`")
            self._bytes[name] = data
        self.variants, self.kernels = {}, {}   # model variants; other kernels (leg press)
        for name in expected:
            if name.endswith(".json"):
                meta = json.loads(self._bytes[name])
                if "variant" in meta:
                    self.variants[meta["variant"]] = meta
                elif "kernel" in meta:
                    self.kernels[meta["kernel"]] = meta
        self._functions: dict = {}
        self._lock = threading.Lock()

    def bytes(self, name: str) -> bytes:
        return self._bytes[name]

    def function(self, name: str):
        """The CasADi Function ``name`` from its ``.casadi`` file, deserialised once."""
        with self._lock:
            if name not in self._functions:
                import casadi
                try:
                    text = self._bytes[f"{name}.casadi"].decode()
                except KeyError:
                    raise ArtefactError(f"generated/ has no {name}.casadi; run `make derive`"
                                        ) from None
                self._functions[name] = casadi.Function.deserialize(text)
            return self._functions[name]


_lock = threading.Lock()
_state: dict = {}


def artefacts() -> Artefacts:
    """The installed generated files (read and verified once per process)."""
    with _lock:
        if "artefacts" not in _state:
            _state["artefacts"] = Artefacts()
        return _state["artefacts"]


def load_function(name: str):
    """The installed ``name.casadi`` as a CasADi Function (cached)."""
    return artefacts().function(name)
