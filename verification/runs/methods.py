"""The methods registry: methods.toml at the top of the repository (or the file WAVE_METHODS names),
one entry a solver (its command line, its options, its MPI ranks, how it says its numerics version,
the sources that key its cache) and the reference policy (which method builds the stored reference,
which is the cross-check). The keys are described in methods.toml itself.

A registry that cannot be used is a RegistryError: one line naming the file and the key.
"""
from __future__ import annotations

import dataclasses
import functools
import os
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_FILE = ROOT / "methods.toml"
# The suite's solver command line (contract §3): a method's options unless its entry says others.
CONTRACT_OPTIONS = {"spacing": ("--spacing", "{spacing}"), "end": ("--end", "{end}"),
                    "courant": ("--courant", "{courant}"), "threads": ("--threads", "{threads}"),
                    "quiet": ("--quiet",)}
KEYS = {"label", "command", "resolution", "ranks", "describe", "numerics_version", "spacing_key",
        "default_spacing", "numerics_version_file", "sources", "snapshots", *CONTRACT_OPTIONS}


class RegistryError(ValueError):
    """A methods registry that cannot be used (one line, naming the file and the key)."""


@dataclasses.dataclass(frozen=True)
class Method:
    name: str
    label: str
    command: tuple[str, ...]
    options: dict            # spacing/end/courant/threads/quiet -> tuple of argument templates
    resolution: str
    ranks: int
    describe: bool
    numerics_version: int | None
    spacing_key: str | None
    default_spacing: float | None
    numerics_version_file: str | None
    sources: tuple[str, ...]
    snapshots: bool

    def expand(self, part: str, build: Path, **values) -> str:
        return part.format(build=build, root=ROOT, **values)

    def executable(self, build: Path) -> Path:
        return Path(self.expand(self.command[0], build, scene="", output=""))

    def describe_command(self, build: Path) -> list[str]:
        """The command up to the scene, then --describe (a script's interpreter and script stay)."""
        head = self.command[:next(i for i, c in enumerate(self.command) if "{scene}" in c)]
        return [self.expand(c, build, scene="", output="") for c in head] + ["--describe"]

    def argv(self, build: Path, scene: Path, output: Path, *, spacing=None, end=None, courant=None,
             threads=None, quiet=True) -> list[str]:
        """The command line of one run (without MPI's launcher and without the solver's own options)."""
        cmd = [self.expand(c, build, scene=scene, output=output) for c in self.command]
        for key, value in (("spacing", spacing), ("end", end), ("courant", courant), ("threads", threads)):
            if value is None:
                continue
            if not self.options[key]:
                raise RegistryError(f"{self.name}: the registry gives it no option for {key} (a run asked for "
                                    f"{key} = {value})")
            text = repr(value) if isinstance(value, float) else str(value)
            cmd += [c.format(**{key: text}) for c in self.options[key]]
        if quiet:
            cmd += list(self.options["quiet"])
        return cmd


@dataclasses.dataclass(frozen=True)
class Registry:
    path: Path
    methods: dict[str, Method]
    reference: str
    crosscheck: str
    reference_options: tuple[str, ...] = ()        # the reference levels' own solver options
    crosscheck_options: tuple[str, ...] = ()       # the cross-check levels'
    crosscheck_courant: float | None = None        # the cross-check levels' courant (None: the scene's)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.methods)

    def __getitem__(self, name: str) -> Method:
        if name not in self.methods:
            raise RegistryError(f"{shown(self.path)}: no method '{name}' (registered: {', '.join(self.methods)})")
        return self.methods[name]


def shown(p: Path) -> str:
    """A path as the harness prints and records it: relative to the repository when inside it."""
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _method(path: Path, name: str, t: dict) -> Method:
    where = f"{shown(path)}: methods.{name}"
    unknown = sorted(set(t) - KEYS)
    if unknown:
        raise RegistryError(f"{where}.{unknown[0]}: not a registry key (keys: {', '.join(sorted(KEYS))})")

    def strings(key, value):
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            raise RegistryError(f"{where}.{key}: must be a list of strings, not {value!r}")
        return tuple(value)

    if "command" not in t:
        raise RegistryError(f"{where}.command: missing (the solver's command line, a list)")
    command = strings("command", t["command"])
    if not command:
        raise RegistryError(f"{where}.command: empty")
    for part in command:
        try:
            part.format(build="", root="", scene="", output="")
        except (KeyError, IndexError, ValueError) as e:
            raise RegistryError(f"{where}.command: '{part}': unknown placeholder {e} (known: {{build}}, {{root}}, "
                                "{scene}, {output})") from None
    if not any("{output}" in c for c in command) or not any("{scene}" in c for c in command):
        raise RegistryError(f"{where}.command: must contain {{scene}} and {{output}}")
    options = {}
    for key, default in CONTRACT_OPTIONS.items():
        opts = strings(key, t[key]) if key in t else default
        if key != "quiet" and opts and not any(f"{{{key}}}" in o for o in opts):
            raise RegistryError(f"{where}.{key}: must contain {{{key}}} (or be [] for no such option)")
        options[key] = opts
    ranks = t.get("ranks", 1)
    if not isinstance(ranks, int) or isinstance(ranks, bool) or ranks < 1:
        raise RegistryError(f"{where}.ranks: must be a positive integer, not {ranks!r}")
    describe = t.get("describe", False)
    if not isinstance(describe, bool):
        raise RegistryError(f"{where}.describe: must be true or false, not {describe!r}")
    version = t.get("numerics_version")
    spacing_key, default_spacing = t.get("spacing_key"), t.get("default_spacing")
    if not describe:
        if not isinstance(version, int) or isinstance(version, bool):
            raise RegistryError(f"{where}.numerics_version: an integer is needed when describe = false")
        if not isinstance(spacing_key, str) or spacing_key.count(".") != 1:
            raise RegistryError(f"{where}.spacing_key: a scene key 'section.key' is needed when describe = false")
        if not isinstance(default_spacing, (int, float)) or isinstance(default_spacing, bool) or default_spacing <= 0:
            raise RegistryError(f"{where}.default_spacing: a positive number (m) is needed when describe = false")
    sources = strings("sources", t.get("sources", []))
    for s in sources:
        if not (ROOT / s).exists():
            raise RegistryError(f"{where}.sources: '{s}' is not in the repository")
    for key in ("label", "resolution", "numerics_version_file"):
        if key in t and not isinstance(t[key], str):
            raise RegistryError(f"{where}.{key}: must be a string, not {t[key]!r}")
    return Method(name, t.get("label", name), command, options, t.get("resolution", "spacing"), ranks, describe,
                  version, spacing_key, None if default_spacing is None else float(default_spacing),
                  t.get("numerics_version_file"), sources, bool(t.get("snapshots", True)))


def load(path: Path) -> Registry:
    try:
        table = tomllib.loads(Path(path).read_text())
    except OSError as e:
        raise RegistryError(f"{shown(Path(path))}: unreadable ({e.strerror})") from None
    except tomllib.TOMLDecodeError as e:
        raise RegistryError(f"{shown(Path(path))}: not TOML ({e})") from None
    path = Path(path)
    methods = table.get("methods")
    if not isinstance(methods, dict) or not methods:
        raise RegistryError(f"{shown(path)}: no [methods.NAME] tables")
    out = {}
    for name, t in methods.items():
        if not name.isidentifier():
            raise RegistryError(f"{shown(path)}: methods.{name}: a method's name must be a word (letters, digits, _)")
        if not isinstance(t, dict):
            raise RegistryError(f"{shown(path)}: methods.{name}: must be a table")
        out[name] = _method(path, name, t)
    policy = table.get("policy", {})
    unknown = sorted(set(policy) - {"reference", "crosscheck", "reference_options", "crosscheck_options",
                                    "crosscheck_courant"})
    if unknown:
        raise RegistryError(f"{shown(path)}: policy.{unknown[0]}: not a policy key")
    for key in ("reference", "crosscheck"):
        if policy.get(key) not in out:
            raise RegistryError(f"{shown(path)}: policy.{key}: {policy.get(key)!r} is not a registered method "
                                f"({', '.join(out)})")
    options = {}
    for key in ("reference_options", "crosscheck_options"):
        v = policy.get(key, [])
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise RegistryError(f"{shown(path)}: policy.{key}: must be a list of strings, not {v!r}")
        options[key] = tuple(v)
    courant = policy.get("crosscheck_courant")
    if courant is not None and (isinstance(courant, bool) or not isinstance(courant, (int, float))
                                or not 0 < courant <= 1):
        raise RegistryError(f"{shown(path)}: policy.crosscheck_courant: must be in (0, 1], not {courant!r}")
    return Registry(path, out, policy["reference"], policy["crosscheck"], options["reference_options"],
                    options["crosscheck_options"], None if courant is None else float(courant))


def registry_file() -> Path:
    p = Path(os.environ.get("WAVE_METHODS", DEFAULT_FILE))
    return p if p.is_absolute() else ROOT / p


@functools.lru_cache(maxsize=None)
def _registry(path: Path) -> Registry:
    return load(path)


def registry() -> Registry:
    """The registry in use (WAVE_METHODS, else methods.toml), read once a process."""
    return _registry(registry_file())
