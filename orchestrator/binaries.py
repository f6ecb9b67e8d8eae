"""Shared libraries checked before ``dlopen``: a damaged one must be a one-line error.

The dynamic loader maps a library's segments as the program headers describe them;
a file shorter than that (a truncated download, a half-written cache entry) is
mapped anyway and the first touch past its end kills the process with SIGBUS.  A
library for another machine or word size fails to load with a message that names
neither.  So before a library is loaded, its ELF header is read: magic, class and
byte order and machine of this interpreter, and the file must be at least as long as
every program header's segment and the section header table say.  On other
platforms (PE, Mach-O) only the file's presence is checked.
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

from .protocol import MasterError

__all__ = ["check_shared_library", "host_machine"]

#: e_machine values of the architectures Python runs on (elf.h).
MACHINES = {3: "x86", 62: "x86-64", 183: "AArch64", 40: "ARM", 243: "RISC-V", 21: "PowerPC64", 22: "S390",
            8: "MIPS", 20: "PowerPC", 2: "SPARC", 43: "SPARC V9", 258: "LoongArch"}


def host_machine() -> tuple[int, int, str]:
    """(ELF class, byte order, e_machine) of this interpreter, read from its own binary."""
    header = Path(sys.executable).resolve().read_bytes()[:64]
    order = "<" if header[5] == 1 else ">"
    return header[4], header[5], struct.unpack_from(order + "H", header, 18)[0]


def check_shared_library(path: Path, what: str) -> None:
    """Refuse (MasterError naming ``what``) a library that cannot be loaded safely here."""
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            data = stream.read(64)
            size = path.stat().st_size
            if sys.platform.startswith("linux"):
                _check_elf(stream, data, size, what)
    except FileNotFoundError:
        raise MasterError(f"{what}: no binary {path.name} for this platform") from None
    except OSError as error:
        raise MasterError(f"{what}: cannot read {path.name} ({error.strerror or error})") from None


def _check_elf(stream, header: bytes, size: int, what: str) -> None:
    if len(header) < 52 or header[:4] != b"\x7fELF":
        raise MasterError(f"{what}: not a shared library (no ELF header)")
    elf_class, byte_order = header[4], header[5]
    if elf_class not in (1, 2) or byte_order not in (1, 2):
        raise MasterError(f"{what}: damaged ELF header")
    order = "<" if byte_order == 1 else ">"
    machine = struct.unpack_from(order + "H", header, 18)[0]
    host_class, host_order, host_machine_id = host_machine()
    if (elf_class, byte_order, machine) != (host_class, host_order, host_machine_id):
        bits = {1: "32-bit", 2: "64-bit"}
        raise MasterError(
            f"{what}: built for {MACHINES.get(machine, f'machine {machine}')} ({bits[elf_class]}), this is "
            f"{MACHINES.get(host_machine_id, f'machine {host_machine_id}')} ({bits[host_class]})"
        )
    if elf_class == 2:
        if len(header) < 64:
            raise MasterError(f"{what}: truncated (the ELF header is incomplete)")
        phoff, shoff = struct.unpack_from(order + "QQ", header, 32)
        phentsize, phnum, shentsize, shnum = struct.unpack_from(order + "HHHH", header, 54)
        program_header = order + "IIQQQQQQ"  # type, flags, offset, vaddr, paddr, filesz, memsz, align
        offset_at, filesz_at = 2, 5
    else:
        phoff, shoff = struct.unpack_from(order + "II", header, 28)
        phentsize, phnum, shentsize, shnum = struct.unpack_from(order + "HHHH", header, 42)
        program_header = order + "IIIIIIII"  # type, offset, vaddr, paddr, filesz, memsz, flags, align
        offset_at, filesz_at = 1, 4
    needed = max(phoff + phentsize * phnum, shoff + shentsize * shnum)
    if needed > size:
        raise MasterError(f"{what}: truncated ({size} bytes, its headers need {needed})")
    entry = struct.calcsize(program_header)
    for index in range(phnum):
        stream.seek(phoff + index * phentsize)
        raw = stream.read(entry)
        if len(raw) < entry:
            raise MasterError(f"{what}: truncated (program header {index} is incomplete)")
        fields = struct.unpack(program_header, raw)
        end = fields[offset_at] + fields[filesz_at]
        if end > size:
            raise MasterError(f"{what}: truncated ({size} bytes, its segments need {end})")
