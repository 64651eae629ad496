#!/usr/bin/env python3
"""The code's shape (issues 15 and 37): source files over 500 lines (outside tests), functions
over 80 lines, import circles between a crate's top-level modules, modules that begin with
`use super::*` outside tests, runtime types of more than 12 fields, and the crates' dependency
rules (`agent` and `world` never depend on each other; `report` on neither, nor on mcap, geo,
geojson or tungstenite; `config` on no other crate of the workspace; `plumbing` on `config` only).

    python3 scripts/dev/code_shape.py [--files N] [--fns N]

A runtime type is a struct that owns state: plain data (anything serde, `repr(C)`, `Copy` or a
clap parser derives for) is not counted, as its fields are a file's or a message's.

Counts a function from its `fn` line to its closing brace (strings, chars and comments skipped).
Exit 1 when anything is over a limit.
"""
import pathlib, re, sys

FILE_LIMIT, FN_LIMIT = 500, 80
args = sys.argv[1:]
if "-h" in args or "--help" in args: print(__doc__.strip()); sys.exit(0)
if "--files" in args: FILE_LIMIT = int(args[args.index("--files") + 1])
if "--fns" in args: FN_LIMIT = int(args[args.index("--fns") + 1])
root = pathlib.Path(__file__).resolve().parents[2]
FN = re.compile(r"^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?(extern\s+\"C\"\s+)?fn\s+(\w+)")


def code_only(text):
    """The text with comments, strings and char literals blanked (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i)); i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]) and (i == 0 or not text[i - 1].isalnum()):
            hashes = re.match(r'r(#*)"', text[i:]).group(1)
            end = '"' + hashes
            j = text.find(end, i + len(hashes) + 2)
            j = n if j < 0 else j + len(end)
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(re.sub(r"[^\n]", " ", text[i:j + 1])); i = j + 1
        elif c == "'":
            m = re.match(r"'(\\.[^']*|[^\\'])'", text[i:])
            if m:
                out.append(" " * len(m.group(0))); i += len(m.group(0))
            else:
                out.append(c); i += 1
        else:
            out.append(c); i += 1
    return "".join(out)


def functions(path):
    lines = code_only(path.read_text()).split("\n")
    found = []
    for k, line in enumerate(lines):
        m = FN.match(line)
        if not m:
            continue
        depth, started = 0, False
        for j in range(k, len(lines)):
            for ch in lines[j]:
                if ch == "{":
                    depth += 1; started = True
                elif ch == "}":
                    depth -= 1
                elif ch == ";" and not started and depth == 0:
                    break  # a declaration without a body
            else:
                if started and depth == 0:
                    found.append((m.group(7), k + 1, j - k + 1))
                    break
                continue
            break
    return found


bad = 0
for path in sorted(root.glob("*/src/**/*.rs")) + sorted(root.glob("*/tests/**/*.rs")) + sorted(root.glob("*/benches/**/*.rs")):
    rel = path.relative_to(root)
    is_test = "tests" in rel.parts or "benches" in rel.parts or rel.name == "tests.rs"
    n = len(path.read_text().splitlines())
    if n > FILE_LIMIT and not is_test:
        print(f"file {rel}: {n} lines"); bad += 1
    for name, line, length in functions(path):
        if length > FN_LIMIT:
            print(f"fn {rel}:{line} {name}: {length} lines"); bad += 1


def top_module(rel_parts):
    """`src/a/b.rs` and `src/a.rs` belong to module `a`; lib.rs and main.rs to none."""
    name = rel_parts[2].removesuffix(".rs")
    return None if name in ("lib", "main") else name


for crate in sorted(p.parent for p in root.glob("*/Cargo.toml")):
    edges = {}
    for path in sorted((crate / "src").glob("**/*.rs")):
        module = top_module(path.relative_to(root).parts)
        if module is None:
            continue
        text = code_only(path.read_text())
        # Test modules may reach anywhere; only the code that ships counts.
        text = text.split("#[cfg(test)]")[0]
        for used in re.findall(r"\bcrate::(\w+)", text):
            if used != module:
                edges.setdefault(module, set()).add(used)
    # Depth-first search for a cycle among the modules.
    state, stack = {}, []

    def visit(m):
        global bad
        state[m] = 1
        stack.append(m)
        for n in sorted(edges.get(m, ())):
            if state.get(n) == 1:
                cycle = stack[stack.index(n):] + [n]
                print(f"import circle in {crate.name}: {' -> '.join(cycle)}"); bad += 1
            elif n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)

def depends(crate, dep):
    """Whether `crate`'s Cargo.toml names `dep`, as a dependency of any kind."""
    toml = (root / crate / "Cargo.toml").read_text()
    return re.search(rf"^{dep}(\.workspace|\s*=)", toml, re.M) is not None


WORKSPACE = ["config", "plumbing", "world", "agent", "report", "hosts", "launcher"]
FORBIDDEN = [("agent", "world"), ("world", "agent")]
FORBIDDEN += [("report", d) for d in ("world", "agent", "hosts", "launcher", "mcap", "geo", "geojson", "tungstenite")]
FORBIDDEN += [("config", d) for d in WORKSPACE if d != "config"]
FORBIDDEN += [("plumbing", d) for d in WORKSPACE if d not in ("plumbing", "config")]
for a, b in FORBIDDEN:
    if depends(a, b):
        print(f"{a} depends on {b}"); bad += 1

# `use super::*` as a module's first line of code hides where every name comes from.
for path in sorted(root.glob("*/src/**/*.rs")):
    rel = path.relative_to(root)
    if rel.name == "tests.rs":
        continue
    first = next((l.strip() for l in code_only(path.read_text()).split("\n") if l.strip()), "")
    if first.startswith("use super::*"):
        print(f"module {rel} begins with use super::*"); bad += 1

# Runtime types: a struct of more than FIELD_LIMIT fields that no derive marks as plain data.
FIELD_LIMIT = 12
STRUCT = re.compile(r"((?:#\[[^\]]*\]\s*)*)(?:pub(?:\([^)]*\))?\s+)?struct\s+(\w+)[^{;(]*\{", re.S)
DATA = re.compile(r"Serialize|Deserialize|repr\(C\)|\bCopy\b|Parser|\bArgs\b")
for path in sorted(root.glob("*/src/**/*.rs")):
    rel = path.relative_to(root)
    text = path.read_text()
    code = code_only(text)
    for m in STRUCT.finditer(code):
        if DATA.search(text[m.start(1):m.end(1)]):
            continue
        depth, j = 1, m.end()
        while depth and j < len(code):
            depth += {"{": 1, "}": -1}.get(code[j], 0); j += 1
        body = code[m.end():j - 1]
        fields = len(re.findall(r"^\s*(?:pub(?:\([^)]*\))?\s+)?\w+\s*:", body, re.M))
        if fields > FIELD_LIMIT:
            line = code[:m.start(2)].count("\n") + 1
            print(f"struct {rel}:{line} {m.group(2)}: {fields} fields"); bad += 1

print(f"{bad} over the limits (files > {FILE_LIMIT} lines outside tests, functions > {FN_LIMIT} lines, "
      f"import circles, use super::*, structs > {FIELD_LIMIT} fields, dependency rules)")
sys.exit(1 if bad else 0)
