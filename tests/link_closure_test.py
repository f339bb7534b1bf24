#!/usr/bin/env python3
"""Every file the build links or includes from the system comes from a package setup.sh brings in.

A Debian -dev package can ship a CMake or pkg-config file that links a library its own dependencies do
not install: dlib's CMake package links libblas.so and liblapack.so by path, and libdlib-dev depends
on neither libblas-dev nor liblapack-dev. A machine that has those for another reason builds; a fresh
Debian 12 that has only what setup.sh installs stops at the link. This test finds such a gap without a
fresh machine: it collects every system file the generated build uses (the libraries on CMake's link
lines, the include directories of compile_commands.json, the CMake config and pkg-config files the
configure step read, the programs the build runs), asks dpkg which
package owns each, and fails for each one outside the dependency closure of setup.sh's package list
(Depends and Pre-Depends, no Recommends, as setup.sh installs with --no-install-recommends) plus what
every Debian system has (Essential and required packages).

Usage: link_closure_test.py [--without PKG,...] SETUP_SH BUILD_DIR [PROGRAM...]
Exit 0 when every file is covered, 1 with one line per uncovered file, 77 (skip) without dpkg.
--without drops packages from setup.sh's list, to show that the check fails without them.
"""
import json
import os
import re
import shlex
import shutil
import subprocess
import sys


def setup_packages(setup_sh):
    """The package names setup.sh installs on this system (`setup.sh --print-packages`)."""
    out = subprocess.run(["sh", setup_sh, "--print-packages"], check=True, capture_output=True, text=True).stdout
    return set(out.split())


def installed_packages():
    """name -> (depends, provides) for every installed package, and the base every Debian system has."""
    fmt = "${Package}\\t${Status}\\t${Essential}\\t${Priority}\\t${Pre-Depends}\\t${Depends}\\t${Provides}\\n"
    out = subprocess.run(["dpkg-query", "-W", "-f", fmt], check=True, capture_output=True, text=True).stdout
    packages, providers, base = {}, {}, set()
    for line in out.splitlines():
        name, status, essential, priority, pre, depends, provides = (line.split("\t") + [""] * 7)[:7]
        if not status.endswith(" installed"):
            continue
        groups = [g for g in (pre + "," + depends).split(",") if g.strip()]
        packages[name] = [[strip_relation(a) for a in g.split("|")] for g in groups]
        providers.setdefault(name, set()).add(name)
        for p in provides.split(","):
            if p.strip():
                providers.setdefault(strip_relation(p), set()).add(name)
        if essential == "yes" or priority == "required":
            base.add(name)
    return packages, providers, base


def strip_relation(item):
    """'libfoo (>= 1.2)' or 'python3:any' -> the package name."""
    return re.sub(r"\s*\(.*\)", "", item).strip().split(":")[0]


def closure(roots, packages, providers):
    """The installed packages apt would bring in for `roots`: for each dependency, the first alternative
    that is installed (apt's own choice on a machine that has none of them)."""
    seen, todo = set(), list(roots)
    while todo:
        name = todo.pop()
        if name in seen or name not in packages:
            continue
        seen.add(name)
        for alternatives in packages[name]:
            for alt in alternatives:
                chosen = sorted(providers.get(alt, ()))
                if chosen:
                    todo.extend(chosen[:1] if alt not in packages else [alt])
                    break
    return seen


def linked_files(build_dir):
    """Absolute paths of the system libraries on every link line CMake generated (Makefiles or Ninja)."""
    libraries, lib_dirs = set(), set()
    lines = []
    for root, _dirs, files in os.walk(build_dir):
        if "link.txt" in files:
            with open(os.path.join(root, "link.txt")) as f:
                lines.append(f.read())
    ninja = os.path.join(build_dir, "build.ninja")
    if os.path.exists(ninja):
        with open(ninja) as f:
            lines += [l.split("=", 1)[1] for l in f if l.strip().startswith(("LINK_LIBRARIES", "LINK_PATH"))]
    names = set()
    for line in lines:
        for word in shlex.split(line):
            for part in word.split(","):  # -Wl,-rpath,... and -Wl,lib.so
                if part.startswith("/") and re.search(r"\.(so(\.[0-9.]+)?|a)$", part):
                    libraries.add(part)
                elif part.startswith("-L/"):
                    lib_dirs.add(part[2:])
            if word.startswith("-l") and len(word) > 2:
                names.add(word[2:])
    compiler = shutil.which("c++") or "c++"
    for name in names:
        found = next((os.path.join(d, f"lib{name}.so") for d in sorted(lib_dirs)
                      if os.path.exists(os.path.join(d, f"lib{name}.so"))), None)
        if not found:
            found = subprocess.run([compiler, f"-print-file-name=lib{name}.so"], capture_output=True,
                                   text=True).stdout.strip()
        if os.path.isabs(found):
            libraries.add(found)
    return {p for p in libraries if not os.path.realpath(p).startswith(os.path.realpath(build_dir) + "/")}


def include_dirs(build_dir):
    """The system include directories every compile command names (-I, -isystem)."""
    path = os.path.join(build_dir, "compile_commands.json")
    if not os.path.exists(path):
        return set()
    dirs = set()
    with open(path) as f:
        for entry in json.load(f):
            words = shlex.split(entry["command"]) if "command" in entry else entry["arguments"]
            for i, word in enumerate(words):
                d = None
                if word in ("-I", "-isystem") and i + 1 < len(words):
                    d = words[i + 1]
                elif word.startswith("-I") and len(word) > 2:
                    d = word[2:]
                if d and d.startswith("/usr/") and os.path.isdir(d):
                    dirs.add(os.path.normpath(d))
    return dirs


def configure_files(build_dir):
    """The system files CMake read while configuring: the packages' CMake config files (recorded as
    the build system's own dependencies) and the pkg-config files of every pkg_check_modules() call,
    with all the modules they require, since a .pc's Requires that is not installed fails pkg-config."""
    files = set()
    makefile = os.path.join(build_dir, "CMakeFiles", "Makefile.cmake")
    if os.path.exists(makefile):
        with open(makefile) as f:
            text = f.read()
        block = re.search(r"set\(CMAKE_MAKEFILE_DEPENDS(.*?)\)", text, re.S)
        files |= set(re.findall(r'"(/[^"]+)"', block.group(1))) if block else set()
    ninja = os.path.join(build_dir, "build.ninja")
    if os.path.exists(ninja):
        with open(ninja) as f:
            for line in f:
                if line.startswith("build build.ninja") and "RERUN_CMAKE" in line:
                    files |= {w.replace("$:", ":") for w in line.split() if w.startswith("/")}
    modules = set()
    with open(os.path.join(build_dir, "CMakeCache.txt")) as f:
        for line in f:
            if line.startswith("__pkg_config_arguments_"):
                words = line.split("=", 1)[1].strip().split(";")
                modules |= {re.split(r"[<>=]", w)[0] for w in words if w and w.upper() != w}
    seen = set()
    while modules - seen:
        module = sorted(modules - seen)[0]
        seen.add(module)
        path = subprocess.run(["pkg-config", "--path", module], capture_output=True, text=True).stdout.strip()
        if path:
            files.add(path)
        for flag in ("--print-requires", "--print-requires-private"):
            out = subprocess.run(["pkg-config", flag, module], capture_output=True, text=True).stdout
            modules |= {line.split()[0] for line in out.splitlines() if line.strip()}
    source_dir = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return {p for p in files if os.path.exists(p) and not p.startswith((os.path.realpath(build_dir) + "/",
                                                                          source_dir + "/"))}


def owners(paths):
    """path -> the packages that own it. A link made by update-alternatives (libblas.so ->
    /etc/alternatives/... -> blas/libblas.so) is owned by nobody: follow it one link at a time to the
    first path a package owns, as the linker does. Debian 12 merges /lib into /usr/lib: try both."""
    chains = {}
    for path in paths:
        chain, p = [], path
        for _ in range(16):
            chain.append(p)
            if p.startswith("/usr/lib/"):
                chain.append(p[len("/usr"):])
            elif p.startswith("/lib/"):
                chain.append("/usr" + p)
            if not os.path.islink(p):
                break
            p = os.path.normpath(os.path.join(os.path.dirname(p), os.readlink(p)))
        chains[path] = chain
    candidates = sorted({c for chain in chains.values() for c in chain})
    out = subprocess.run(["dpkg-query", "-S", *candidates], capture_output=True, text=True).stdout
    owned = {}
    for line in out.splitlines():
        pkgs, _, owned_path = line.rpartition(": ")
        if pkgs and not pkgs.startswith("diversion"):
            owned.setdefault(owned_path.strip(), set()).update(strip_relation(x) for x in pkgs.split(", "))
    return {path: next((owned[c] for c in chain if c in owned), set()) for path, chain in chains.items()}


def main(argv):
    without = set()
    if len(argv) > 2 and argv[1] == "--without":
        without = set(argv[2].split(","))
        argv = argv[:1] + argv[3:]
    if len(argv) < 3:
        print(next(l for l in __doc__.splitlines() if l.startswith("Usage:")), file=sys.stderr)
        return 64
    if not shutil.which("dpkg-query"):
        print("skipped: not a Debian system (no dpkg-query)")
        return 77
    setup_sh, build_dir, programs = argv[1], argv[2], argv[3:]
    packages, providers, base = installed_packages()
    wanted = setup_packages(setup_sh) - without
    absent = sorted(p for p in wanted if p not in packages)
    if absent:
        print(f"setup.sh's packages not installed here (run ./setup.sh first): {' '.join(absent)}")
        return 1
    covered = closure(wanted | base, packages, providers)
    files = (linked_files(build_dir) | include_dirs(build_dir) | configure_files(build_dir) |
             {shutil.which(p) or p for p in programs})
    failures = 0
    for path, pkgs in sorted(owners(files).items()):
        if not pkgs:
            print(f"{path}: used by the build but owned by no Debian package (a newcomer will not have it)")
            failures += 1
        elif not pkgs & covered:
            print(f"{path}: from {' or '.join(sorted(pkgs))}, which neither setup.sh nor its packages' "
                  f"dependencies install: add it to setup.sh")
            failures += 1
    print(f"{len(files)} files (libraries, include directories, CMake and pkg-config files, programs) checked against "
          f"{len(covered)} packages (setup.sh's {len(wanted)} and their dependencies): "
          f"{'all covered' if not failures else f'{failures} not covered'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
