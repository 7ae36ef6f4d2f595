#!/usr/bin/env python3
"""Fails when host/CMakeLists.txt's copy of the compiler flags differs from
mk/flags.mk, the one definition the makefiles use.

mk/flags.mk is evaluated by make itself, so what is compared is what the
makefiles really pass. From CMakeLists.txt it reads the C and C++ standard
(CMAKE_<LANG>_EXTENSIONS OFF gives -std=c99, unset or ON -std=gnu99), the
DOTCAL_*_WARNINGS and DOTCAL_C_DEFINES lists, and checks that every C
library applies the C lists and every C++ module the C++ one. It also fails
when a makefile that should include mk/flags.mk spells the flags out again.

Run from the repository's root: python3 mk/check_flags.py [CMAKELISTS]
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

# The makefiles that must take their flags from mk/flags.mk, not spell them out.
MAKEFILES = ("mk/c.mk", "firmware/firmware.mk", "tests/fuzz/fuzz.mk")
COPIED_FLAG = re.compile(r"(?<![\w-])(-std=|-Wall\b|-Wextra\b|-D_POSIX_C_SOURCE)")
MAKE_VARS = ("DC_C_STD", "DC_C_WARNINGS", "DC_C_DEFINES", "DC_CXX_STD", "DC_CXX_WARNINGS")


def make_values(flags_mk: Path) -> dict[str, list[str]]:
    # One single-line recipe per variable, so no tab is needed in the makefile text.
    printer = "".join(f"print-{v}: ; @echo '{v}=$({v})'\n" for v in MAKE_VARS)
    printer += "print: " + " ".join(f"print-{v}" for v in MAKE_VARS) + "\n"
    out = subprocess.run(
        ["make", "-s", "--no-print-directory", "-f", str(flags_mk), "-f", "-", "print"],
        input=printer,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    values: dict[str, list[str]] = {}
    for line in out.splitlines():
        name, _, value = line.partition("=")
        values[name] = value.split()
    return values


def cmake_commands(text: str) -> list[tuple[str, list[str]]]:
    """(command, arguments) of every command in a CMake file; comments dropped.
    Enough for this file's plain arguments (no quoted parentheses)."""
    text = re.sub(r"#[^\n]*", "", text)
    return [
        (m.group(1).lower(), m.group(2).split())
        for m in re.finditer(r"\b([A-Za-z_][A-Za-z0-9_]*)\s*\(([^()]*)\)", text)
    ]


def main(argv: list[str]) -> int:
    cmakelists = Path(argv[1] if len(argv) > 1 else "host/CMakeLists.txt")
    flags_mk = Path("mk/flags.mk")
    make = make_values(flags_mk)
    commands = cmake_commands(cmakelists.read_text())
    sets = {args[0]: args[1:] for cmd, args in commands if cmd == "set" and args}

    def std(lang: str, plus: str) -> list[str]:
        # CMake's default for CMAKE_<LANG>_EXTENSIONS is ON: -std=gnu99, -std=gnu++17.
        level = sets.get(f"CMAKE_{lang}_STANDARD", ["(unset)"])[0]
        ext = sets.get(f"CMAKE_{lang}_EXTENSIONS", ["ON"])[0].upper()
        base = "c" if ext in ("OFF", "0", "FALSE", "NO") else "gnu"
        return [f"-std={base}{plus}{level}"]

    cmake = {
        "DC_C_STD": std("C", ""),
        "DC_C_WARNINGS": sets.get("DOTCAL_C_WARNINGS", []),
        "DC_C_DEFINES": [f"-D{d}" for d in sets.get("DOTCAL_C_DEFINES", [])],
        "DC_CXX_STD": std("CXX", "++"),
        "DC_CXX_WARNINGS": sets.get("DOTCAL_CXX_WARNINGS", []),
    }
    problems = [
        f"{name}: mk/flags.mk has {' '.join(make.get(name, []))!r}, "
        f"{cmakelists} has {' '.join(cmake[name])!r}"
        for name in MAKE_VARS
        if make.get(name, []) != cmake[name]
    ]

    # Every target must take its flags from the mirrored lists.
    applied: dict[tuple[str, str], list[str]] = {}
    for cmd, args in commands:
        if cmd in ("target_compile_options", "target_compile_definitions") and args:
            applied.setdefault((cmd, args[0]), []).extend(args[1:])
    wanted = []
    for cmd, args in commands:
        if cmd == "add_library" and args:
            wanted += [
                ("target_compile_options", args[0], "${DOTCAL_C_WARNINGS}"),
                ("target_compile_definitions", args[0], "${DOTCAL_C_DEFINES}"),
            ]
        elif cmd == "pybind11_add_module" and args:
            wanted.append(("target_compile_options", args[0], "${DOTCAL_CXX_WARNINGS}"))
    if not wanted:
        problems.append(f"{cmakelists}: no add_library or pybind11_add_module found")
    problems += [
        f"{cmakelists}: {target} has no {cmd}(... {var})"
        for cmd, target, var in wanted
        if var not in applied.get((cmd, target), [])
    ]

    for name in MAKEFILES:
        lines = Path(name).read_text().splitlines()
        if "include mk/flags.mk" not in lines:
            problems.append(f"{name} does not include mk/flags.mk")
        problems += [
            f"{name}:{n}: spells out a flag of mk/flags.mk: {line.strip()}"
            for n, line in enumerate(lines, 1)
            if COPIED_FLAG.search(line.split("#", 1)[0])
        ]

    for p in problems:
        print(f"check_flags: {p}", file=sys.stderr)
    if problems:
        print(
            "check_flags: the flags live in mk/flags.mk, which host/CMakeLists.txt mirrors",
            file=sys.stderr,
        )
        return 1
    print(f"check_flags: {cmakelists} mirrors mk/flags.mk ({len(wanted)} target flag sets)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
