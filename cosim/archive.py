"""Archives from anyone: an SSP or an FMU is untrusted input, read and unpacked by the same rules as
cosim-master's (cosim-master/src/archive.rs). Each goes into a fresh private folder (tempfile.mkdtemp:
random name, mode 0700, never reused); only plain files and folders are created, never a link or a
device; an entry whose path would leave the folder is refused by name; the entry count and the unpacked
sizes have limits checked before anything is written, and again while writing; XML is read only up to a
size."""

import dataclasses
import pathlib
import re
import shutil
import stat
import tempfile
import zipfile


@dataclasses.dataclass(frozen=True)
class Limits:
    max_entries: int = 10_000
    max_entry_bytes: int = 256 << 20
    max_total_bytes: int = 1 << 30
    max_xml_bytes: int = 16 << 20


LIMITS = Limits()
PLAIN = re.compile(r"[A-Za-z0-9_.-]{1,200}")


class ArchiveError(ValueError):
    """An archive, or a path or name taken from it, that the runner refuses."""


def is_plain_name(name):
    """A name that may stand as one path component (letters, digits, _ - .), not starting with a dot."""
    return bool(PLAIN.fullmatch(name or "")) and not name.startswith(".")


def is_inside(path):
    """A relative path inside an archive: plain components only, no '..', no root, no backslash."""
    if not path or "\\" in path or path.startswith("/"):
        return False
    return all(part not in ("", ".", "..") for part in path.rstrip("/").split("/"))


def open_archive(path, limits=LIMITS, label=None):
    """A zipfile.ZipFile whose every entry has been checked against the rules and limits."""
    label = label or str(path)
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as e:
        raise ArchiveError(f"{label} is not a zip archive: {e}") from None
    entries = archive.infolist()
    if len(entries) > limits.max_entries:
        raise ArchiveError(f"{label}: {len(entries)} entries, more than the limit of {limits.max_entries}")
    names, total = set(), 0
    for entry in entries:
        name = entry.filename
        if name.rstrip("/") in names:
            raise ArchiveError(f"{label}: the entry '{name}' appears twice")
        names.add(name.rstrip("/"))
        kind = stat.S_IFMT(entry.external_attr >> 16)
        if kind == stat.S_IFLNK:
            raise ArchiveError(f"{label}: the entry '{name}' is a symbolic link, which is never created")
        if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
            raise ArchiveError(f"{label}: the entry '{name}' is not a plain file or folder")
        if not is_inside(name):
            raise ArchiveError(f"{label}: the entry '{name}' would leave the archive's folder")
        if entry.file_size > limits.max_entry_bytes:
            raise ArchiveError(f"{label}: the entry '{name}' unpacks to {entry.file_size} bytes, more than the limit "
                               f"of {limits.max_entry_bytes}")
        total += entry.file_size
    if total > limits.max_total_bytes:
        raise ArchiveError(f"{label}: unpacks to {total} bytes, more than the limit of {limits.max_total_bytes}")
    return archive


def read(archive, name, limit, label="the archive"):
    """One entry's bytes, at most `limit` of them (the sizes the headers state are not trusted)."""
    try:
        with archive.open(name) as entry:
            data = entry.read(limit + 1)
    except KeyError:
        raise ArchiveError(f"no {name} in {label}") from None
    if len(data) > limit:
        raise ArchiveError(f"{label}: {name} is larger than the limit of {limit} bytes")
    return data


def private_folder(purpose):
    return pathlib.Path(tempfile.mkdtemp(prefix=f"cosim-{purpose}-"))


def unpack(archive, folder, limits=LIMITS, label="the archive"):
    """Unpacks a checked archive into `folder`: plain files and folders only, each created new (never
    opened if something is there), and no more bytes than the limits, counted as they are written."""
    written = 0
    for entry in archive.infolist():
        target = folder.joinpath(*entry.filename.rstrip("/").split("/"))
        if entry.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        allowed = min(limits.max_entry_bytes, limits.max_total_bytes - written)
        with archive.open(entry) as source, open(target, "xb") as out:
            while chunk := source.read(1 << 20):
                written += len(chunk)
                if written > limits.max_total_bytes or out.tell() + len(chunk) > allowed:
                    raise ArchiveError(f"{label}: {entry.filename} unpacks to more than its headers say, past the limits")
                out.write(chunk)


def remove(folder):
    shutil.rmtree(folder, ignore_errors=True)
