"""Find the system C compiler that alpaqa's run-time build of the OCP needs, before CMake is asked to.

alpaqa generates C for the OCP and builds it with CMake + Ninja (both from pip) and the *system* C
compiler, which pip cannot install. CMake looks at ``$CC`` first, then ``cc`` on PATH; we look in the
same places (plus ``gcc`` and ``clang``) so a missing compiler is one clear `CompilerMissingError`
naming what to install, instead of CMake's "CMAKE_C_COMPILER not set" deep inside a build log.
The CLI turns it into exit 2 (bad environment, like bad input).
"""

from __future__ import annotations

import os
import shutil

__all__ = ["CompilerMissingError", "INSTALL_HINT", "MpcBuildError", "find_c_compiler", "require_c_compiler"]

# Searched on PATH in this order when $CC is unset; `cc` first because CMake tries it first.
COMPILER_NAMES = ("cc", "gcc", "clang")

INSTALL_HINT = (
    "install a C compiler: `sudo apt-get install gcc` on Debian/Ubuntu, `sudo dnf install gcc` on "
    "Fedora, `xcode-select --install` on macOS; or point $CC at one"
)


class MpcBuildError(RuntimeError):
    """The OCP could not be generated, compiled or loaded (`gcs.mpc.build_cache`)."""


class CompilerMissingError(MpcBuildError):
    """No usable C compiler: the MPC's PANOC problem cannot be built."""


def find_c_compiler(env: dict[str, str] | None = None) -> str | None:
    """The compiler CMake would use: $CC if set (a name on PATH or a path), else cc/gcc/clang on PATH."""
    environ = os.environ if env is None else env
    path = environ.get("PATH", os.defpath)
    cc = environ.get("CC", "").strip()
    if cc:
        # $CC may carry flags ("gcc -m64"); CMake takes the first word as the program.
        return shutil.which(cc.split()[0], path=path)
    for name in COMPILER_NAMES:
        found = shutil.which(name, path=path)
        if found:
            return found
    return None


def require_c_compiler(env: dict[str, str] | None = None) -> str:
    """The compiler's path, or `CompilerMissingError` saying what is missing and how to install it."""
    found = find_c_compiler(env)
    if found is not None:
        return found
    environ = os.environ if env is None else env
    cc = environ.get("CC", "").strip()
    where = (
        f"$CC is set to {cc!r}, which is not an executable"
        if cc
        else f"none of {', '.join(COMPILER_NAMES)} is on PATH"
    )
    msg = (
        f"the MPC is compiled to C at run time (alpaqa + CMake) and needs a C compiler, but {where}; "
        f"{INSTALL_HINT}"
    )
    raise CompilerMissingError(msg)
