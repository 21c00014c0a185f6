#!/usr/bin/env python3
"""The layer rule: a library folder includes and links only from its own layer or the layers below.

The order is defined here, once (README.md draws it):

    core < io < sim < eval, mapbase < models < idl < dds < server, client, trainer < tools, python

Checked, for every C/C++ source and header under each layer folder:
  - #include "reloc/<layer>/..." / <reloc/<layer>/...> (and the generated wire headers of idl/,
    Localization.h, Training.h, Ros2.h and their *PubSubTypes.h / *TypeObject.h) name a layer at the
    same rank or below; reloc/<name>/ that is no layer is an error too;
  - the folders with a dependency budget (core: Eigen only; the public headers of io: no PCL,
    spdlog or OpenSSL; dds and client: no libtorch) include nothing outside it;
and for every CMakeLists.txt under a layer folder:
  - target_link_libraries names only targets defined in a folder at the same rank or below;
  - ${CMAKE_SOURCE_DIR}/<folder> or ${PROJECT_SOURCE_DIR}/<folder> (include paths, sources) name a
    folder at the same rank or below.
dds/ and client/ do not see models/ at all (NOT_SEEN). Folders of the same rank do not use each other (only a folder's own files are "same").
tests/ and bench/ sit on top of everything and are not checked.

Usage: check_layers.py [--root DIR]   exit 0: clean; 1: violations, one line each (file:line: ...)
       check_layers.py --self-test    checks that a planted violation of each kind is reported
"""
import argparse
import os
import re
import sys
import tempfile

# Lowest first. A folder may use itself and any folder of a lower rank.
LAYERS = [
    ["core"],
    ["io"],
    ["sim"],
    ["eval", "mapbase"],
    ["models"],
    ["idl"],
    ["dds"],
    ["server", "client", "trainer"],
    ["tools", "python"],
]
RANK = {folder: rank for rank, group in enumerate(LAYERS) for folder in group}

# Lower layers a folder must not see all the same: the wire and the client work on the torch-free
# result of core, with no models headers on their include path and no models target linked.
NOT_SEEN = {"dds": {"models"}, "client": {"models"}}

# Include prefixes a folder must not use (its dependency budget), by folder and sub-path.
FORBIDDEN = {
    "core": ["pcl/", "torch/", "ATen/", "c10/", "spdlog/", "nlohmann/", "CLI/", "fastdds/",
             "fastrtps/", "fastcdr/", "openssl/", "omp.h"],
    "io/include": ["pcl/", "spdlog/", "openssl/", "torch/", "ATen/", "fastdds/", "CLI/"],
    "dds": ["torch/", "ATen/", "c10/"],
    "client": ["torch/", "ATen/", "c10/"],
}
# omp.h is fine in core's sources (OpenMP is a private build option there), not in its headers.
FORBIDDEN_EXCEPT = {("core", "omp.h"): "core/src/"}

SOURCE_EXT = (".cpp", ".cc", ".cxx", ".c", ".hpp", ".hh", ".h", ".hxx", ".inl")
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]')
IDL_HEADER_RE = re.compile(r"^(Localization|Training|Ros2)(PubSubTypes|TypeObject)?\.h$")
TARGET_DEF_RE = re.compile(r"\b(?:add_library|add_executable|pybind11_add_module)\s*\(\s*([A-Za-z0-9_.+-]+)")
LINK_RE = re.compile(r"\btarget_link_libraries\s*\(([^)]*)\)", re.S)
SRCDIR_RE = re.compile(r"\$\{(?:CMAKE_SOURCE_DIR|PROJECT_SOURCE_DIR)\}/([A-Za-z0-9_.-]+)")


def order_text():
    return " < ".join(", ".join(g) for g in LAYERS)


def layer_of_include(path):
    """The layer an include names, None for third-party/system/local headers, '?name' for an
    unknown reloc/ namespace."""
    m = re.match(r"reloc/([A-Za-z0-9_]+)/", path)
    if m:
        name = m.group(1)
        return name if name in RANK else "?" + name
    if IDL_HEADER_RE.match(os.path.basename(path)) and "/" not in path:
        return "idl"
    return None


def strip_cmake_comments(text):
    out = []
    for line in text.splitlines():
        # '#' starts a comment unless inside a quoted string (good enough for these files).
        in_str = False
        cut = len(line)
        for i, ch in enumerate(line):
            if ch == '"':
                in_str = not in_str
            elif ch == "#" and not in_str:
                cut = i
                break
        out.append(line[:cut])
    return "\n".join(out)


def line_of(text, pos):
    return text.count("\n", 0, pos) + 1


def walk_files(root, folder):
    base = os.path.join(root, folder)
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        for f in sorted(filenames):
            yield os.path.join(dirpath, f)


def check(root):
    errors = []
    present = [f for f in RANK if os.path.isdir(os.path.join(root, f))]
    # Targets -> defining folder.
    target_folder = {}
    for folder in present:
        for path in walk_files(root, folder):
            if os.path.basename(path) != "CMakeLists.txt":
                continue
            text = strip_cmake_comments(open(path, encoding="utf-8").read())
            for m in TARGET_DEF_RE.finditer(text):
                target_folder[m.group(1)] = folder

    def bad(folder, used):
        return used != folder and (RANK[used] >= RANK[folder] or used in NOT_SEEN.get(folder, ()))

    def rule(folder, used):
        if used in NOT_SEEN.get(folder, ()) and RANK[used] < RANK[folder]:
            return f"{folder}/ must not see {used}/ (the localization result is in core/)"
        return (f"{folder}/ (rank {RANK[folder]}) may use only itself and lower layers, "
                f"not {used}/ (rank {RANK[used]}); order: {order_text()}")

    for folder in present:
        for path in walk_files(root, folder):
            rel = os.path.relpath(path, root)
            name = os.path.basename(path)
            if name == "CMakeLists.txt":
                raw = open(path, encoding="utf-8").read()
                text = strip_cmake_comments(raw)
                for m in LINK_RE.finditer(text):
                    for tok in m.group(1).split():
                        used = target_folder.get(tok)
                        if used and bad(folder, used):
                            errors.append(f"{rel}:{line_of(text, m.start())}: links {tok} "
                                          f"(defined in {used}/): " + rule(folder, used))
                for m in SRCDIR_RE.finditer(text):
                    used = m.group(1)
                    if used in RANK and bad(folder, used):
                        errors.append(f"{rel}:{line_of(text, m.start())}: refers to "
                                      f"{m.group(0)}: " + rule(folder, used))
                continue
            if not name.endswith(SOURCE_EXT):
                continue
            with open(path, encoding="utf-8", errors="replace") as fh:
                lines = fh.read().splitlines()
            for n, line in enumerate(lines, 1):
                m = INCLUDE_RE.match(line)
                if not m:
                    continue
                inc = m.group(1)
                used = layer_of_include(inc)
                if used is not None:
                    if used.startswith("?"):
                        errors.append(f'{rel}:{n}: includes "{inc}": reloc/{used[1:]}/ is no '
                                      f"layer (layers: {order_text()})")
                    elif bad(folder, used):
                        errors.append(f'{rel}:{n}: includes "{inc}": ' + rule(folder, used))
                for scope, prefixes in FORBIDDEN.items():
                    if not (rel + "/").startswith(scope + "/") and not rel.startswith(scope + "/"):
                        continue
                    for p in prefixes:
                        if inc.startswith(p):
                            allowed_under = FORBIDDEN_EXCEPT.get((scope, p))
                            if allowed_under and rel.startswith(allowed_under):
                                continue
                            errors.append(f'{rel}:{n}: includes "{inc}": {scope}/ must not '
                                          f"depend on {p.rstrip('/')}")
    return errors


def write(root, rel, text):
    path = os.path.join(root, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def self_test():
    """A clean miniature tree passes; each planted violation is reported, naming file and include."""
    ok = True
    with tempfile.TemporaryDirectory() as root:
        write(root, "core/CMakeLists.txt", "add_library(reloc_core a.cpp)\n")
        write(root, "core/src/a.cpp", '#include "reloc/core/a.hpp"\n#include <omp.h>\n#include <Eigen/Core>\n')
        write(root, "io/CMakeLists.txt", "add_library(reloc_io b.cpp)\ntarget_link_libraries(reloc_io PUBLIC reloc_core)\n")
        write(root, "io/src/b.cpp", '#include "reloc/core/a.hpp"\n#include <pcl/io/pcd_io.h>\n')
        write(root, "models/CMakeLists.txt", "add_library(reloc_models c.cpp)  # links reloc_dds in a comment\n"
              "target_link_libraries(reloc_models PUBLIC reloc_io)\n")
        write(root, "dds/CMakeLists.txt", "add_library(reloc_dds d.cpp)\n")
        write(root, "dds/include/reloc/dds/d.hpp", '#include <Localization.h>\n#include "reloc/core/a.hpp"\n')
        clean = check(root)
        if clean:
            ok = False
            print("self-test: the clean tree was reported:", *clean, sep="\n  ")
        planted = {
            "core/src/bad.cpp": ('#include "reloc/models/localizer.hpp"\n', 'core/src/bad.cpp:1: includes "reloc/models/localizer.hpp"'),
            "io/include/reloc/io/bad.hpp": ('#include <pcl/point_types.h>\n', 'io/include/reloc/io/bad.hpp:1: includes "pcl/point_types.h"'),
            "dds/src/bad.cpp": ('#include <torch/torch.h>\n', 'dds/src/bad.cpp:1: includes "torch/torch.h"'),
            "core/include/reloc/core/wire.hpp": ('#include <Localization.h>\n', 'core/include/reloc/core/wire.hpp:1: includes "Localization.h"'),
            "io/src/old.cpp": ('#include "reloc/common/log.hpp"\n', 'io/src/old.cpp:1: includes "reloc/common/log.hpp": reloc/common/ is no layer'),
            "dds/CMakeLists.txt": ("add_library(reloc_dds d.cpp)\ntarget_include_directories(reloc_dds PUBLIC\n  ${CMAKE_SOURCE_DIR}/models/include)\n"
                                   "target_link_libraries(reloc_dds PUBLIC reloc_core)\n",
                                   "dds/CMakeLists.txt:3: refers to ${CMAKE_SOURCE_DIR}/models: dds/ must not see models/"),
            "dds/src/convert.cpp": ('#include "reloc/models/localizer.hpp"\n', 'dds/src/convert.cpp:1: includes "reloc/models/localizer.hpp": dds/ must not see models/'),
            "io/CMakeLists.txt": ("add_library(reloc_io b.cpp)\ntarget_include_directories(reloc_io PRIVATE ${PROJECT_SOURCE_DIR}/models/src)\n",
                                  "io/CMakeLists.txt:2: refers to ${PROJECT_SOURCE_DIR}/models: io/ (rank 1)"),
            "models/src/up.cpp": ('#include <vector>\n#include "reloc/dds/convert.hpp"\n', 'models/src/up.cpp:2: includes "reloc/dds/convert.hpp": models/ (rank 4)'),
            "core/CMakeLists.txt": ("add_library(reloc_core a.cpp)\ntarget_link_libraries(reloc_core\n  PUBLIC reloc_io)\n",
                                    "core/CMakeLists.txt:2: links reloc_io (defined in io/)"),
        }
        for rel, (text, expect) in planted.items():
            old = None
            path = os.path.join(root, rel)
            if os.path.exists(path):
                old = open(path, encoding="utf-8").read()
            write(root, rel, text)
            errs = check(root)
            want = expect
            if not any(e.startswith(want) for e in errs):
                ok = False
                print(f"self-test: planted violation in {rel} not reported as '{want}...'; got:",
                      *errs, sep="\n  ")
            if old is None:
                os.remove(path)
            else:
                write(root, rel, old)
        if check(root):
            ok = False
            print("self-test: the restored tree is not clean")
    print("self-test:", "ok" if ok else "FAILED")
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."),
                    help="the source tree (default: this checkout)")
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    if a.self_test:
        return self_test()
    root = os.path.abspath(a.root)
    missing = [f for f in ("core", "io") if not os.path.isdir(os.path.join(root, f))]
    if missing:
        print(f"{root}: no {', '.join(missing)}/ folder: not a reloc source tree", file=sys.stderr)
        return 2
    errors = check(root)
    for e in errors:
        print(e)
    if errors:
        print(f"{len(errors)} layer violation(s); order: {order_text()}")
        return 1
    print(f"layers ok: {order_text()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
