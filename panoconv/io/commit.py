"""Putting finished files in place: one by rename, a set all-or-nothing, and repair after a kill.

One file is replaced by one ``rename``: a reader sees the old file or the new
one, never a mix. A set of files (a cube's faces) needs more, since renames
come one at a time. :func:`commit_files` does, for a set (in one folder, or in
a few: per-eye files may have a folder each):

1. every new file is complete, checked and fsync'ed in its temporary;
2. each existing target gets a *backup*: a hard link ``.NAME.panoconv-….old``
   (no data is copied);
3. a *journal* ``.NAME.panoconv-….journal`` lists target, temporary, backup
   and the identity (device, inode, size, mtime) of the old and the new file;
   it is fsync'ed (one copy in each folder of the set, paths relative to it),
   then the renames start;
4. each temporary is renamed over its target;
5. the folders are fsync'ed, the journals removed, then the backups.

If a rename fails, the writer rolls back at once: every target already
replaced gets its backup renamed over it (or is removed if it did not exist),
and the error says so. If the writer is killed during step 4 (or the roll-back
fails too), the journal stays; :func:`recover_folder` rolls the set back to the
old files. It runs at the start of every later write into the folder and can
be called directly. A roll-back touches only targets that still hold the file
this set wrote, so a set written again since is left as it is.

What a reader of the folder may see: the old set, or the new set once the
writer returned; between a kill during step 4 and the next recovery, a mix.
Where the filesystem has no hard links, there are no backups: the journal then
rolls *forward* (the remaining temporaries are renamed in place).

:func:`recover_folder` also removes the leftovers of dead processes of this
host (temporaries, backups, journals), never another host's or a live
process's (see :mod:`.tempfiles`). Tests and design notes: docs/writing.md.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import ImageIOError
from .tempfiles import owner_is_gone, parse_temp_name, temp_path, temp_stem

__all__ = ["RecoveryReport", "check_replaceable", "commit_files", "recover_folder",
           "replace_file"]

_JOURNAL = ".journal"
_BACKUP = ".old"


def os_reason(exc: OSError) -> str:
    """``exc``'s system message in lower case ("permission denied"), for one-line errors."""
    text = exc.strerror or str(exc)
    return text[:1].lower() + text[1:]


def check_replaceable(target: str | os.PathLike[str]) -> None:
    """Refuse to replace a file this user could not write in place.

    ``cp`` onto a read-only file owned by someone else fails; a rename in a
    world-writable folder would succeed and change the file's owner and mode.
    panoconv does what ``cp`` does.

    Raises
    ------
    ImageIOError
        If ``target`` exists and is a folder or not writable by this user.
    """
    target = os.fspath(target)
    try:
        info = os.stat(target)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise ImageIOError(f"cannot replace {target}: {os_reason(exc)}") from exc
    if stat.S_ISDIR(info.st_mode):
        raise ImageIOError(f"cannot replace {target}: it is a folder")
    effective = os.access in os.supports_effective_ids
    if not os.access(target, os.W_OK, effective_ids=effective):
        raise ImageIOError(
            f"cannot replace {target}: permission denied (this user may not write it)")


def _adopt_metadata(tmp: str, target: str) -> None:
    """Give ``tmp`` the mode, and as far as allowed the owner and group, of ``target``."""
    try:
        old = os.stat(target)
    except FileNotFoundError:
        return
    uid = old.st_uid if os.geteuid() == 0 else -1
    with contextlib.suppress(PermissionError):  # a group this user is not in
        os.chown(tmp, uid, old.st_gid)
    os.chmod(tmp, stat.S_IMODE(old.st_mode) & ~(stat.S_ISUID | stat.S_ISGID))


def replace_file(tmp: str | os.PathLike[str], target: str | os.PathLike[str]) -> None:
    """Rename the finished file ``tmp`` over ``target`` (atomic), keeping ``target``'s mode.

    Raises
    ------
    ImageIOError
        If ``target`` may not be replaced (:func:`check_replaceable`) or the
        rename fails ("cannot replace …: permission denied"); ``tmp`` is left.
    """
    tmp, target = os.fspath(tmp), os.fspath(target)
    check_replaceable(target)
    try:
        _adopt_metadata(tmp, target)
        os.replace(tmp, target)
    except OSError as exc:
        raise ImageIOError(f"cannot replace {target}: {os_reason(exc)}") from exc


def _identity(path: str) -> list[int] | None:
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return None
    return [info.st_dev, info.st_ino, info.st_size, info.st_mtime_ns]


def _fsync_folder(folder: str) -> None:
    with contextlib.suppress(OSError):  # some filesystems refuse to open folders
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _remove(path: str | None) -> None:
    if path is not None:
        with contextlib.suppress(FileNotFoundError):
            os.remove(path)


def commit_files(pairs: Sequence[tuple[str, str]]) -> None:
    """Move finished temporaries over their targets, all or none (see the module notes).

    Parameters
    ----------
    pairs
        ``(temporary, target)`` per file; every temporary complete and closed,
        each in its target's folder. A single pair is one :func:`replace_file`.

    Raises
    ------
    ImageIOError
        If a target may not be replaced (nothing is touched then), or a rename
        fails: the targets already replaced are restored first, and the
        message says whether that worked. The temporaries are removed.
    """
    pairs = [(os.fspath(tmp), os.fspath(target)) for tmp, target in pairs]
    if len(pairs) == 1:
        replace_file(*pairs[0])
        return
    # Usually one folder; per-eye files may have one each (render/%V/…): then every
    # folder holds a copy of the journal, so recovering any of them restores the set.
    folders = list(dict.fromkeys(os.path.dirname(os.path.abspath(t)) for _, t in pairs))
    for _, target in pairs:
        check_replaceable(target)
    try:
        entries, journals = _prepare(folders, pairs)
    except OSError as exc:
        raise ImageIOError(f"cannot replace {pairs[0][1]}: {os_reason(exc)}") from exc
    folder = folders[0]  # entries are relative to it
    done = 0
    try:
        for tmp, target in pairs:
            os.replace(tmp, target)
            done += 1
    except BaseException as exc:
        failed = pairs[done][1]
        reason = os_reason(exc) if isinstance(exc, OSError) else type(exc).__name__
        _undo(folder, entries, journals, failed, reason, done, exc)
        raise
    for each in folders:
        _fsync_folder(each)
    for journal in journals:
        _remove(journal)
    for entry in entries:
        _remove(_abs(folder, entry["backup"]))


def _relative(entry: dict[str, Any], folder: str) -> dict[str, Any]:
    """``entry`` with its paths relative to ``folder``."""
    return {k: os.path.relpath(v, folder) if k in ("target", "new", "backup") and v else v
            for k, v in entry.items()}


def _prepare(folders: list[str], pairs: list[tuple[str, str]]
             ) -> tuple[list[dict[str, Any]], list[str]]:
    """Steps 2–3 of the module notes: backups, then the journal in every folder of the
    set; returns (entries relative to the first folder, journals)."""
    entries: list[dict[str, Any]] = []  # absolute paths until written
    journals: list[str] = []
    rollback = True
    try:
        for tmp, target in pairs:
            _adopt_metadata(tmp, target)
            old = _identity(target)
            backup = None
            if old is not None and rollback:
                backup = temp_path(target, _BACKUP)
                try:
                    os.link(target, backup, follow_symlinks=False)
                except OSError:  # no hard links here: roll forward instead
                    rollback, backup = False, None
            entries.append(dict(target=os.path.abspath(target), new=os.path.abspath(tmp),
                                backup=backup and os.path.abspath(backup),
                                new_id=_identity(tmp), old_id=old))
        if not rollback:
            for entry in entries:
                _remove(entry.pop("backup"))
                entry["backup"] = None
        mode = "rollback" if rollback else "rollforward"
        for folder in folders:
            first = next(t for _, t in pairs if os.path.dirname(os.path.abspath(t)) == folder)
            journal = temp_path(os.path.join(folder, os.path.basename(first)), _JOURNAL)
            _write_journal(journal, dict(version=1, mode=mode,
                                         entries=[_relative(e, folder) for e in entries]))
            journals.append(journal)
            _fsync_folder(folder)
    except BaseException:
        for journal in journals:
            _remove(journal)
        for entry in entries:
            _remove(entry["backup"])
        raise
    return [_relative(e, folders[0]) for e in entries], journals


def _write_journal(path: str, data: dict[str, Any]) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    try:
        raw = json.dumps(data).encode()
        if os.write(fd, raw) != len(raw):
            raise OSError(28, "No space left on device")
        os.fsync(fd)
    except BaseException:
        os.close(fd)
        _remove(path)
        raise
    os.close(fd)


def _undo(folder: str, entries: list[dict[str, Any]], journals: list[str], failed: str,
          reason: str, done: int, exc: BaseException) -> None:
    """A rename of step 4 failed: restore the old set now, or leave the journal for later."""
    mode = "rollback" if all(e["backup"] or e["old_id"] is None for e in entries) else "rollforward"
    if mode == "rollforward":
        if isinstance(exc, OSError):
            raise ImageIOError(
                f"cannot replace {failed}: {reason}; {done} of {len(entries)} files of the set "
                f"were replaced (no hard links here to keep the old ones): the next write in "
                f"{folder} completes the set") from exc
        return  # interrupted: the journal completes the set later
    try:
        _roll_back(folder, entries)
        for journal in journals:
            _remove(journal)
    except OSError as undo_exc:
        if isinstance(exc, OSError):
            raise ImageIOError(
                f"cannot replace {failed}: {reason}; restoring the previous files failed too "
                f"({os_reason(undo_exc)}): the next write in {folder} restores them") from exc
        return
    if isinstance(exc, OSError):
        raise ImageIOError(
            f"cannot replace {failed}: {reason}; the previous files were kept") from exc


def _abs(folder: str, name: str | None) -> str | None:
    return None if name is None else os.path.join(folder, name)


def _roll_back(folder: str, entries: list[dict[str, Any]]) -> None:
    """Put every target back as it was before the set's commit; idempotent."""
    for entry in entries:
        tmp, target = _abs(folder, entry["new"]), _abs(folder, entry["target"])
        backup = _abs(folder, entry["backup"])
        assert tmp is not None and target is not None
        if os.path.lexists(tmp):
            os.remove(tmp)  # never renamed: the target is still the old file
        elif _identity(target) == entry["new_id"]:  # this set's file is in place
            if backup is not None and os.path.lexists(backup):
                os.replace(backup, target)
            elif entry["old_id"] is None:
                _remove(target)
        _remove(backup)


def _roll_forward(folder: str, entries: list[dict[str, Any]]) -> None:
    """Rename the set's remaining temporaries over targets that still hold the old file."""
    for entry in entries:
        tmp, target = _abs(folder, entry["new"]), _abs(folder, entry["target"])
        assert tmp is not None and target is not None
        if os.path.lexists(tmp):
            if _identity(target) == entry["old_id"]:
                os.replace(tmp, target)
            else:  # written again since: the newer file wins
                os.remove(tmp)


@dataclass(frozen=True)
class RecoveryReport:
    """What :func:`recover_folder` did.

    Attributes
    ----------
    sets
        Targets (first file of each set) of interrupted set commits that were
        rolled back (or forward, where there are no hard links).
    removed
        Leftover temporaries, backups and journals of dead processes removed.
    freed_bytes
        Their total size in bytes.
    """

    sets: tuple[str, ...] = ()
    removed: tuple[str, ...] = ()
    freed_bytes: int = 0


def _candidates(folder: str) -> Iterator[str]:
    try:
        with os.scandir(folder) as it:
            for entry in it:  # names only: no stat per file
                if ".panoconv-" in entry.name and entry.name.startswith("."):
                    yield entry.name
    except (FileNotFoundError, NotADirectoryError, PermissionError):
        return


def _read_journal(path: str) -> dict[str, Any] | None:
    try:
        with open(path, "rb") as fh:
            data = json.loads(fh.read())
        if not isinstance(data, dict) or not isinstance(data.get("entries"), list):
            return None
        return data
    except (OSError, ValueError):
        return None  # written only partly: its renames never began


def recover_folder(folder: str | os.PathLike[str]) -> RecoveryReport:
    """Finish interrupted set commits and remove the leftovers of dead processes in ``folder``.

    Runs at the start of every write into a folder; safe to run at any time,
    from several processes at once. Only files of dead processes of this host
    are touched (:func:`~panoconv.io.tempfiles.owner_is_gone`).

    Parameters
    ----------
    folder
        The folder to repair (not recursive). A missing or unreadable folder is
        left alone.

    Returns
    -------
    RecoveryReport
    """
    folder = os.path.abspath(os.fspath(folder))
    names = list(_candidates(folder))
    if not names:
        return RecoveryReport()
    # Files named by any journal (of a live process too) are left to that
    # journal's recovery: another process may be recovering it right now.
    protected: set[str] = set()
    journals: list[tuple[str, dict[str, Any] | None]] = []
    for name in names:
        if name.endswith(_JOURNAL):
            path = os.path.join(folder, name)
            data = _read_journal(path)
            if data is not None:
                for entry in data["entries"]:
                    protected.update(str(entry.get(k)) for k in ("new", "backup"))
            journals.append((path, data))
    sets: list[str] = []
    removed: list[str] = []
    freed = 0
    for path, data in journals:
        owner = parse_temp_name(os.path.basename(path))
        if owner is None or not owner_is_gone(owner, path):
            continue
        claimed = temp_path(os.path.join(folder, temp_stem(os.path.basename(path))), _JOURNAL)
        try:
            os.rename(path, claimed)  # only one process wins a journal
        except FileNotFoundError:
            continue
        entries = data["entries"] if data is not None else []
        try:
            if data is not None and data.get("mode") == "rollforward":
                _roll_forward(folder, entries)
            elif data is not None:
                _roll_back(folder, entries)
        except OSError:
            continue  # the claimed journal stays: a later run tries again
        except (KeyError, TypeError):
            entries = []  # not a journal of ours after all
        if entries:
            sets.append(os.path.join(folder, str(entries[0].get("target"))))
        for entry in entries:
            for key in ("new", "backup"):
                protected.discard(str(entry.get(key)))
        _remove(claimed)
    for name in names:
        if name.endswith(_JOURNAL) or name in protected:
            continue
        path = os.path.join(folder, name)
        owner = parse_temp_name(name)
        if owner is None or not owner_is_gone(owner, path):
            continue
        try:
            size = os.lstat(path).st_size
            os.remove(path)
        except FileNotFoundError:
            continue
        except OSError:
            continue  # e.g. another user's file: not ours to remove
        removed.append(path)
        freed += size
    return RecoveryReport(tuple(sets), tuple(removed), freed)
