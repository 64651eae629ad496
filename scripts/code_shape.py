#!/usr/bin/env python3
"""Issue 15's shape limits: source files over 500 lines (outside tests), functions over 80 lines,
import circles between a crate's top-level modules, and `agent` and `world` importing each other.

    python3 scripts/code_shape.py [--files N] [--fns N]

Counts a function from its `fn` line to its closing brace (strings, chars and comments skipped).
Exit 1 when anything is over a limit.
"""
import pathlib, re, sys

FILE_LIMIT, FN_LIMIT = 500, 80
args = sys.argv[1:]
if "--files" in args: FILE_LIMIT = int(args[args.index("--files") + 1])
if "--fns" in args: FN_LIMIT = int(args[args.index("--fns") + 1])
root = pathlib.Path(__file__).resolve().parent.parent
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

for a, b in (("agent", "world"), ("world", "agent")):
    toml = (root / a / "Cargo.toml").read_text()
    if re.search(rf"^{b}(\.workspace|\s*=)", toml, re.M):
        print(f"{a} depends on {b}"); bad += 1

print(f"{bad} over the limits (files > {FILE_LIMIT} lines outside tests, functions > {FN_LIMIT} lines, import circles)")
sys.exit(1 if bad else 0)
