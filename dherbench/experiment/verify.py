"""`dherbench verify`: a stored run's first epochs trained again from its own recipe, compared with what is stored.

A run's bits are a function of its effective configuration and of the CPU type
it ran on (torch picks its float kernels by CPU, ``provenance.cpu``). The
retrain rebuilds the request from config.json (``RunConfig.reproducing``: the
same run id) and trains it with ``train(stop_after=N)``: the full run, stopped
after N epochs, so every setting that reads the planned length (DQN's epsilon
schedule over ``planned_total_steps``) keeps the full run's value; cutting
``--epochs`` would train another run on another schedule. It trains in a
temporary folder, removed afterwards: nothing stored is ever written.
"""

from __future__ import annotations

import math
import random
import struct
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow.parquet as pq

from ..checks import is_number
from . import provenance, store
from .config import config_hash

IGNORED_COLUMNS = frozenset(store.TIMING_COLUMNS)  # what differs between two runs of one configuration
DEFAULT_EPOCHS = 2


@dataclass(frozen=True)
class Target:
    """A stored run to check: its folder, its config.json, how many epochs it stores, and what may keep its bits
    from matching here (``cpu_note``: another or no recorded CPU type; ``package_notes``: other versions)."""

    run_id: str
    folder: Path
    saved: dict
    epochs_stored: int
    cpu_note: str | None = None
    package_notes: tuple[str, ...] = ()
    rows: tuple[dict, ...] = ()  # the stored metrics, one row per epoch

    @property
    def expected_identical(self) -> bool:
        return self.cpu_note is None

    def describe(self) -> str:
        s = self.saved
        return (f"{s.get('task')} {s.get('method')} ({s.get('algo')}), velocity {s.get('velocity')}, "
                f"seed {s.get('seed')}")

    def notes(self, any_cpu: bool) -> list[str]:
        """What is said up front: why its bits may not match here, and what happens to it."""
        lines = []
        if self.cpu_note:
            lines.append(f"{self.run_id}: {self.cpu_note}: its bits are not expected to match; " + (
                "checked anyway (--any-cpu): differences are reported, not failed" if any_cpu else
                "skipped (--any-cpu checks it anyway)"))
        if self.package_notes:
            lines.append(f"{self.run_id}: warning: made with other package versions: {', '.join(self.package_notes)}")
        return lines


@dataclass(frozen=True)
class Difference:
    """One column that differs: from which epoch (its values there) and by how much at most (numeric columns)."""

    column: str
    epoch: int
    stored: object
    retrained: object
    max_abs: float | None = None  # over the epochs compared; None where the column is not numeric
    nan_on_one_side: bool = False
    not_written: bool = False  # stored, but today's code does not write the column

    def text(self) -> str:
        if self.not_written:
            return f"{self.column}: stored, but the retrain does not write it"
        out = (f"{self.column}: from epoch {self.epoch} (stored {_value(self.stored)}, "
               f"retrained {_value(self.retrained)})")
        if self.max_abs is not None and self.max_abs > 0:
            out += f", max |diff| {self.max_abs:.6g}"
        if self.nan_on_one_side:
            out += ", NaN on one side"
        return out


@dataclass(frozen=True)
class Verdict:
    target: Target
    epochs: int  # the epochs compared
    differences: tuple[Difference, ...] = ()
    unstored: tuple[str, ...] = field(default=())  # columns the retrain writes that the stored file predates
    error: str | None = None  # the run could not be trained again (one line)

    @property
    def identical(self) -> bool:
        return self.error is None and not self.differences

    @property
    def failed(self) -> bool:
        """A difference that counts (only where the bits were expected to match: the same CPU type), or an error."""
        return self.error is not None or (bool(self.differences) and self.target.expected_identical)

    def result(self) -> str:
        word = "error" if self.error else "identical" if self.identical else "differs"
        return word if self.target.expected_identical or self.error else f"{word} (another CPU type)"

    def row(self) -> tuple[str, ...]:
        """run_id, task, method, seed, epochs compared / planned, result (``ROW_COLUMNS``)."""
        s = self.target.saved
        return (self.target.run_id, str(s.get("task")), str(s.get("method")), str(s.get("seed")),
                f"{self.epochs}/{s.get('epochs')}", self.result())

    def lines(self) -> list[str]:
        """Its details: each column that differs, columns not compared, or the error."""
        run_id = self.target.run_id
        if self.error:
            return [f"{run_id} could not be trained again: {self.error}"]
        out = [f"{run_id} {d.text()}" for d in self.differences]
        if self.unstored:
            out.append(f"{run_id} not compared (the stored file predates them): {', '.join(self.unstored)}")
        return out


ROW_COLUMNS = ("run_id", "task", "method", "seed", "epochs", "result")


def summary(verdicts: list[Verdict], epochs: int, skipped: int = 0) -> str:
    """The last line: how many identical, how many differ (and where that does not fail), skipped."""
    same = sum(v.identical for v in verdicts)
    failed = sum(v.failed for v in verdicts)
    elsewhere = sum(not v.identical and not v.failed for v in verdicts)
    line = f"{same} of {len(verdicts)} run(s) identical over their first {epochs} epoch(s)"
    if failed:
        line += f"; {failed} differ" + (" or could not be trained again" if any(v.error for v in verdicts) else "")
    if elsewhere:
        line += f"; {elsewhere} differ on another CPU type (reported, not failed)"
    if skipped:
        line += f"; {skipped} skipped (another CPU type)"
    return line


# --- choosing what to check ------------------------------------------------------------------------------------


def find_folder(results: str | Path, name: str) -> Path:
    """A stored run's folder by run id or unique prefix; ``ValueError`` (one line, what to do) otherwise."""
    runs = Path(results) / store.RUNS
    if not runs.is_dir():
        raise ValueError(f"no stored runs under {runs} (a mistyped --results?)")
    candidates = sorted(p for p in runs.glob(f"{name}*") if p.is_dir()) if name and "/" not in name else []
    exact = [p for p in candidates if p.name == name]
    if exact:
        return exact[0]
    if not candidates:
        from .grid import available_grids

        raise ValueError(f"no run {name!r} under {runs}, nor a grid of that name; `dherbench status --results "
                         f"{results}` lists the run ids, and the grids are {', '.join(available_grids())} or a "
                         ".toml path")
    if len(candidates) > 1:
        names = ", ".join(p.name for p in candidates[:6]) + (" ..." if len(candidates) > 6 else "")
        raise ValueError(f"run prefix {name!r} matches {len(candidates)} runs ({names}); give more characters")
    return candidates[0]


def named_runs(results: str | Path, names: list[str], here: dict) -> list[Target]:
    """The runs named by id or unique prefix, each once; ``ValueError`` (one line) for the first that is unknown
    or cannot be checked."""
    targets: dict[str, Target] = {}
    for name in names:
        target = load(find_folder(results, name), here)
        targets.setdefault(target.run_id, target)
    return list(targets.values())


def grid_runs(results: str | Path, run_ids: list[str], here: dict) -> tuple[list[Target], list[str]]:
    """(a grid's stored runs, in its order; "skipped <reason>" for each folder that cannot be checked): one bad
    folder leaves the rest checked, as ``status`` does."""
    targets, skipped = [], []
    for run_id in dict.fromkeys(run_ids):
        folder = store.run_dir(results, run_id)
        if (folder / store.METRICS).exists():
            try:
                targets.append(load(folder, here))
            except ValueError as error:
                skipped.append(f"skipped {error}")
    return targets, skipped


def load(folder: Path, here: dict | None = None) -> Target:
    """A stored run as a ``Target``; ``ValueError`` (one line) where its folder cannot be checked."""
    try:
        saved = store.read_json(folder / store.CONFIG)
    except ValueError as error:
        raise ValueError(f"{error}; restore the run's committed config.json or leave the run out") from None
    effective = saved.get("effective")
    if not isinstance(effective, dict):
        raise ValueError(f"{folder}: config.json has no effective configuration (`dherbench migrate` re-keys it)")
    try:
        hashed = config_hash(effective)
    except (TypeError, ValueError, AttributeError) as error:
        raise ValueError(f"{folder}: config.json's effective configuration is malformed ({error})") from None
    if hashed != folder.name:
        raise ValueError(f"{folder}: config.json's effective configuration hashes to {hashed}, not {folder.name}; "
                         "restore the run's committed config.json or leave the run out")
    metrics = folder / store.METRICS
    if not metrics.exists():
        raise ValueError(f"run {folder.name} stores no metrics yet; verify a run with finished epochs "
                         f"(`dherbench status` shows how far each is)")
    try:
        rows = tuple(pq.read_table(metrics).to_pylist())
    except Exception as error:  # a truncated or foreign file
        raise ValueError(f"{metrics}: unreadable ({type(error).__name__}); restore the run's committed "
                         "metrics.parquet or leave the run out") from None
    if not rows:
        raise ValueError(f"run {folder.name} stores no finished epoch yet; verify a run with finished epochs")
    here = provenance.cpu() if here is None else here
    return Target(folder.name, folder, saved, len(rows), cpu_note(saved, here), package_notes(saved), rows)


def cpu_note(saved: dict, here: dict) -> str | None:
    """None where the run was made on this machine's CPU type (model and torch kernels), else why its bits are
    not expected to match here."""
    record = (saved.get("provenance") or {}).get("cpu")
    if not isinstance(record, dict) or not record.get("model"):
        return "it records no CPU type (made before 0.3.0)"
    same = record.get("model") == here.get("model") and record.get("torch_capability") in (
        None, here.get("torch_capability"))
    return None if same else f"made on {cpu_text(record)}, this machine is {cpu_text(here)}"


def cpu_text(record: dict) -> str:
    capability = record.get("torch_capability")
    return f"{record.get('model')}" + (f" ({capability})" if capability else "")


def package_notes(saved: dict) -> tuple[str, ...]:
    """Each recorded package version that differs from the installed one: "torch 2.12.0 (installed 2.13.0)"."""
    recorded = (saved.get("provenance") or {}).get("packages")
    if not isinstance(recorded, dict):
        return ()
    notes = []
    for name, version in sorted(recorded.items()):
        installed = provenance.package_version(name)
        if version != installed:
            notes.append(f"{name} {version} (installed {installed or 'none'})")
    return tuple(notes)


def sample(targets: list[Target], k: int, seed: int = 0) -> list[Target]:
    """``k`` of ``targets``, those made on this CPU type first; within each, a fixed shuffle (the same sample on
    every call, spread over the grid rather than its first cells)."""
    rng = random.Random(seed)
    here = [t for t in targets if t.expected_identical]
    elsewhere = [t for t in targets if not t.expected_identical]
    rng.shuffle(here)
    rng.shuffle(elsewhere)
    return (here + elsewhere)[:k]


def cpu_seconds(targets: list[Target], epochs: int, results: str | Path) -> float:
    """What retraining costs, from the speeds measured in ``results`` (``plan``'s estimate)."""
    from .config import StoredRun
    from .plan import measured_speed, seconds_per_episode

    speed, total = measured_speed(results), 0.0
    for t in targets:
        run = StoredRun.from_stored(t.saved, t.run_id)
        total += min(epochs, t.epochs_stored) * run.episodes_per_epoch * seconds_per_episode(
            speed, run, provenance.cpu_model())
    return total


# --- retraining and comparing ----------------------------------------------------------------------------------


def request(target: Target):
    """The request that trains the stored run again under its id; ``ValueError`` (one line) where today's code
    cannot (a setting it no longer has, or one it now computes otherwise)."""
    from .config import RunConfig

    try:
        return RunConfig.reproducing(target.saved)
    except (ValueError, KeyError, TypeError) as error:
        commit = (target.saved.get("provenance") or {}).get("git_commit")
        where = f"check out its recorded commit {commit[:12]} to verify it" if commit else "it cannot be verified here"
        reason = str(error) if isinstance(error, ValueError) else f"config.json lacks {error}"
        raise ValueError(f"run {target.run_id}: {reason}; {where}") from None


def retrain(target: Target, epochs: int, on_epoch: Callable[[dict], None] | None = None) -> list[dict]:
    """The run's first ``epochs`` epochs trained again in a temporary folder; their rows as stored (parquet)."""
    from .train import train

    config = request(target)
    with tempfile.TemporaryDirectory(prefix="dherbench-verify-") as tmp:
        train(config, out=tmp, on_epoch=on_epoch, resume=False, stop_after=epochs)
        return pq.read_table(store.run_dir(tmp, config.run_id) / store.METRICS).to_pylist()


def stored_rows(target: Target, epochs: int) -> list[dict]:
    """The stored metrics of the run's first ``epochs`` epochs (as read when the run was chosen)."""
    return list(target.rows[:epochs])


def verify(target: Target, epochs: int = DEFAULT_EPOCHS, on_epoch: Callable[[dict], None] | None = None) -> Verdict:
    """Retrain the run's first ``epochs`` (at most what it stores) and compare them with the stored ones; a run
    that fails to train is a verdict with its error, so the others are still checked."""
    epochs = min(epochs, target.epochs_stored)
    try:
        new = retrain(target, epochs, on_epoch)
    except Exception as error:
        return Verdict(target, epochs, error=f"{type(error).__name__}: {' '.join(str(error).split())}")
    differences, unstored = compare(stored_rows(target, epochs), new)
    return Verdict(target, epochs, tuple(differences), tuple(unstored))


def compare(stored: list[dict], retrained: list[dict]) -> tuple[list[Difference], list[str]]:
    """Column by column, epoch by epoch, timing columns aside: (the stored columns that differ, the retrain's
    columns that the stored rows do not have). Equal means the same bits (NaN equals NaN)."""
    stored_columns = list(dict.fromkeys(k for row in stored for k in row))
    new_columns = set(k for row in retrained for k in row)
    differences = []
    for column in stored_columns:
        if column in IGNORED_COLUMNS:
            continue
        if column not in new_columns:
            differences.append(Difference(column, 0, stored[0].get(column), None, not_written=True))
            continue
        pairs = [(i, a.get(column), b.get(column)) for i, (a, b) in enumerate(zip(stored, retrained))]
        pairs += [(i, a.get(column), _ABSENT) for i, a in enumerate(stored[len(retrained):], len(retrained))]
        unequal = [(i, a, b) for i, a, b in pairs if not same_bits(a, b)]
        if not unequal:
            continue
        first, a, b = unequal[0]
        epoch = stored[first].get("epoch", first)
        numeric = [(x, y) for _, x, y in unequal if is_number(x) and is_number(y)]
        finite = [abs(x - y) for x, y in numeric if math.isfinite(x) and math.isfinite(y)]
        max_abs = max(finite) if finite else (None if not numeric else math.nan)
        nan_one_side = any(math.isnan(x) != math.isnan(y) for x, y in numeric)
        differences.append(Difference(column, epoch, a, b, max_abs, nan_one_side))
    unstored = sorted(new_columns - set(stored_columns) - IGNORED_COLUMNS)
    return differences, unstored


def same_bits(a, b) -> bool:
    """Whether two stored values are the same bits: floats by their IEEE encoding (any NaN equals any NaN)."""
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or struct.pack("<d", a) == struct.pack("<d", b)
    return type(a) is type(b) and a == b


_ABSENT = type("Absent", (), {"__repr__": lambda self: "absent"})()


def _value(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else repr(value) if isinstance(value, str) else str(value)
