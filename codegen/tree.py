"""Writing and checking a generated tree on disk.

A generated folder belongs to the toolchain: every file in it carries the generated preamble.
Writing fills a temporary sibling folder and swaps it into place, so an interrupted run leaves
either the old tree or the new one, never half of one.
"""

from __future__ import annotations

import difflib
import os
import re
import shutil
import tempfile
from pathlib import Path

from tricept.codegen.casadi_layout import restamp, stamped_version

STAMP = "DO NOT EDIT. Regenerate with `tricept generate`"


class TreeError(RuntimeError):
    """The output folder cannot be (over)written safely; the message names the path."""


def foreign_files(out_dir: Path) -> list[Path]:
    foreign = []
    for path in sorted(out_dir.iterdir()):
        if not path.is_file():
            foreign.append(path)
            continue
        try:
            head = path.read_bytes()[:1024].decode("utf-8", "replace")
        except OSError:
            head = ""
        if STAMP not in head:
            foreign.append(path)
    return foreign


def write_tree(files: dict[str, str], out_dir: Path) -> None:
    """Replace ``out_dir`` with exactly ``files``; refuse if it holds files we did not write."""
    out_dir = Path(out_dir)
    if out_dir.exists():
        if not out_dir.is_dir():
            raise TreeError(f"{out_dir}: exists and is not a folder")
        foreign = foreign_files(out_dir)
        if foreign:
            raise TreeError(f"{out_dir}: holds {foreign[0].name}, which tricept did not generate; "
                            "choose an empty or generated folder")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.new-", dir=out_dir.parent))
    try:
        for name, text in files.items():
            with open(tmp / name, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
        mask = os.umask(0o022)  # read by setting it, restored at once
        os.umask(mask)
        os.chmod(tmp, 0o777 & ~mask)  # as mkdir would make it, not mkdtemp's 0700
        if out_dir.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
            os.rmdir(old)
            os.rename(out_dir, old)
            os.rename(tmp, out_dir)
            shutil.rmtree(old)
        else:
            os.rename(tmp, out_dir)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def check_tree(files: dict[str, str], out_dir: Path, context_lines: int = 3, max_lines: int = 12) -> list[str]:
    """Differences between ``files`` and ``out_dir``, one summary per file; empty if identical."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return [f"{out_dir}: missing folder (run `tricept generate`)"]
    problems = []
    present = {p.name for p in out_dir.iterdir()}
    for name, text in files.items():
        path = out_dir / name
        if name not in present:
            problems.append(f"{path}: missing")
            continue
        on_disk = path.read_text(encoding="utf-8", errors="replace")
        if on_disk != text:
            diff = list(difflib.unified_diff(on_disk.splitlines(), text.splitlines(), f"{path} (committed)",
                                             f"{path} (fresh derivation)", n=context_lines, lineterm=""))
            changed = sum(1 for d in diff if d[:1] in "+-" and d[:3] not in ("+++", "---"))
            shown = "\n".join("    " + d for d in diff[:max_lines])
            more = f"\n    ... ({len(diff) - max_lines} more diff lines)" if len(diff) > max_lines else ""
            problems.append(f"{path}: differs ({changed} lines changed)\n{shown}{more}")
    for name in sorted(present - files.keys()):
        problems.append(f"{out_dir / name}: not produced by the derivation")
    return problems


def check_versioned_tree(files: dict[str, str], out_dir: Path, header: str,
                         running: str) -> tuple[list[str], str | None]:
    """``check_tree``, telling a CasADi version change from a real difference.

    When the committed tree is stamped with another CasADi version than ``running``, the fresh
    files are restamped with it (codegen.casadi_layout.restamp) and compared again: nothing left
    means the same code under two version stamps, which passes. Otherwise the problems stand,
    and the line returned says whether the model stamp is the same (then the bytes that differ
    are CasADi's own: its common-subexpression passes changed between versions) or not.
    """
    problems = check_tree(files, out_dir)
    header_path = Path(out_dir) / header
    if not problems or not header_path.is_file() or header not in files:
        return problems, None
    committed = header_path.read_text(encoding="utf-8", errors="replace")
    stamped = stamped_version(committed)
    if stamped is None or stamped == running:
        return problems, None
    restamped = check_tree({n: restamp(t, running, stamped) for n, t in files.items()}, out_dir)
    if not restamped:
        return [], (f"generated with CasADi {stamped}, checked with CasADi {running}: identical apart from the "
                    f"version stamp (`tricept generate` restamps it)")
    same_model = _model_stamp(committed) == _model_stamp(files[header])
    cause = ("the model is the same, so the difference is CasADi's: its output changed between these versions; "
             f"check with casadi=={stamped}, or run `tricept generate` to adopt {running}"
             if same_model else "and the model changed too")
    return restamped, (f"the committed tree was generated with CasADi {stamped} and this is CasADi {running}; "
                       f"beyond the version stamp {len(restamped)} file(s) differ: {cause}")


def _model_stamp(header_text: str) -> str | None:
    m = re.search(r"content SHA-256 ([0-9a-f]{64})", header_text)
    return m.group(1) if m else None
