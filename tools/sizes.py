#!/usr/bin/env python3
"""Sizes of the production code: files and functions over the house limits.

Production code is every tracked `.rs` file that is not under a `tests/`,
`benches/` or `vendor/` folder; inside a file, a `#[cfg(test)]` module is
test code and its functions are not counted (the file's length is: a file
is read whole). The limits: no file over 1,000 lines and no function over
100 lines.

    tools/sizes.py              the listing; exit 1 if a limit is broken
    tools/sizes.py --top 20     also the 20 longest functions
    tools/sizes.py --over 80    also every function over 80 lines

Functions are found by their `fn` keyword and measured from that line to
the line of their closing brace, with strings, characters and comments
skipped, so a brace inside them does not count.
"""

import argparse
import os
import re
import subprocess
import sys

FILE_LIMIT = 1000
FN_LIMIT = 100


def production_files(root):
    out = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "*.rs"],
        cwd=root, capture_output=True, text=True, check=True,
    ).stdout.split()
    skip = ("tests/", "benches/", "vendor/", "target/")
    return sorted(
        f for f in out
        if not any(f.startswith(s) or f"/{s}" in f for s in skip)
        and os.path.isfile(os.path.join(root, f))
    )


def code_mask(text):
    """`text` with strings, characters and comments blanked (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif (m := re.match(r'b?r(#*)"', text[i:i + 12])) and (
            i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")
        ):
            end = '"' + m.group(1)
            j = text.find(end, i + m.end())
            j = n if j < 0 else j + len(end)
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            j += 1
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == "'" and (m := re.match(r"'(\\.|\\u\{[0-9a-fA-F]+\}|[^\\'])'", text[i:i + 12])):
            out.append(" " * m.end())
            i += m.end()
        else:
            out.append(c)
            i += 1
    return "".join(out)


def test_ranges(code):
    """Line ranges (1-based, inclusive) of `#[cfg(test)]` items."""
    ranges = []
    for m in re.finditer(r"#\[cfg\(test\)\]", code):
        start = code.count("\n", 0, m.start()) + 1
        brace = code.find("{", m.end())
        semi = code.find(";", m.end())
        if brace < 0 or (0 <= semi < brace):
            continue
        end = match_brace(code, brace)
        ranges.append((start, code.count("\n", 0, end) + 1))
    return ranges


def match_brace(code, open_at):
    depth = 0
    for j in range(open_at, len(code)):
        if code[j] == "{":
            depth += 1
        elif code[j] == "}":
            depth -= 1
            if depth == 0:
                return j
    return len(code) - 1


FN = re.compile(r"\bfn\s+([A-Za-z_][A-Za-z0-9_]*)")


def functions(code):
    """(name, first line, last line) of every function with a body."""
    found = []
    for m in FN.finditer(code):
        # The body's brace comes before any `;` that would end a declaration.
        j, depth = m.end(), 0
        while j < len(code):
            ch = code[j]
            if ch in "(<[":
                depth += 1
            elif ch in ")>]":
                depth -= 1
            elif ch == "{" and depth <= 0:
                break
            elif ch == ";" and depth <= 0:
                j = -1
                break
            j += 1
        if j < 0 or j >= len(code):
            continue
        end = match_brace(code, j)
        first = code.count("\n", 0, m.start()) + 1
        found.append((m.group(1), first, code.count("\n", 0, end) + 1))
    return found


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=0, help="list the N longest functions")
    ap.add_argument("--over", type=int, default=0, help="list every function over N lines")
    ap.add_argument("--root", default=os.path.join(os.path.dirname(__file__), ".."))
    a = ap.parse_args()
    root = os.path.abspath(a.root)
    long_files, fns = [], []
    for f in production_files(root):
        with open(os.path.join(root, f), encoding="utf-8") as fh:
            text = fh.read()
        lines = text.count("\n") + (0 if text.endswith("\n") else 1)
        if lines > FILE_LIMIT:
            long_files.append((lines, f))
        code = code_mask(text)
        tests = test_ranges(code)
        for name, first, last in functions(code):
            if any(s <= first <= e for s, e in tests):
                continue
            fns.append((last - first + 1, f, first, name))
    fns.sort(reverse=True)
    over_limit = [x for x in fns if x[0] > FN_LIMIT]
    print(f"production files: {len(production_files(root))}, functions: {len(fns)}")
    print(f"files over {FILE_LIMIT} lines: {len(long_files)}")
    for lines, f in sorted(long_files, reverse=True):
        print(f"  {f}: {lines}")
    print(f"functions over {FN_LIMIT} lines: {len(over_limit)}")
    for n, f, line, name in over_limit:
        print(f"  {f}:{line} {name}: {n}")
    if a.over:
        over = [x for x in fns if x[0] > a.over]
        print(f"functions over {a.over} lines: {len(over)}")
        for n, f, line, name in over:
            print(f"  {f}:{line} {name}: {n}")
    if a.top:
        print(f"the {a.top} longest functions:")
        for n, f, line, name in fns[: a.top]:
            print(f"  {f}:{line} {name}: {n}")
    return 1 if long_files or over_limit else 0


if __name__ == "__main__":
    sys.exit(main())
