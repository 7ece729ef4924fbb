#!/usr/bin/env python3
"""Lists the C++ functions of the libraries and tools that are longer than a limit (default 100
lines, from the line of the opening brace to the closing one) and exits 1 when there are any.

  scripts/function_lengths.py            # check: every function <= 100 lines
  scripts/function_lengths.py --top 10   # the 10 longest, whatever their length

A function is a brace block opened at namespace or class scope after a parameter list; strings,
character literals and comments are skipped. Tests and benchmarks are not checked (a test case
is a list of checks, not a function to read as one)."""
import argparse
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
FOLDERS = ["core", "logs", "noise", "pipeline", "models", "train", "infer", "app"]
SCOPE = re.compile(r"\b(namespace|class|struct|union|enum)\b[^()]*$|extern\s+\"C\"\s*$")


def strip(text):
    """The text with comments, strings and character literals blanked (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif text.startswith('R"', i):
            m = re.match(r'R"([^(]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) if m else -1
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (j - i - 1) + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    """(name, first line, lines) of every function defined in a file."""
    text = strip(path.read_text())
    stack = []  # per open brace: (is a scope, is a function, line, name)
    start = 0  # where the text before the next brace begins
    line = 1
    for i, c in enumerate(text):
        if c == "\n":
            line += 1
        elif c in ";":
            start = i + 1
        elif c == "{":
            head = text[start:i]
            inside_function = any(not scope for scope, _, _, _ in stack)
            is_scope = not inside_function and bool(SCOPE.search(head.strip()))
            is_function = (not inside_function and not is_scope and ")" in head and
                           not re.search(r"=\s*$", head.strip()))
            name = ""
            if is_function:
                m = re.search(r"([~\w:]+(?:operator\s*\S+)?)\s*\(", head)
                name = m.group(1) if m else head.strip().split("\n")[-1][:40]
            stack.append((is_scope, is_function, line, name))
            start = i + 1
        elif c == "}":
            if stack:
                _, is_function, first, name = stack.pop()
                if is_function:
                    yield name, first, line - first + 1
            start = i + 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max", type=int, default=100, help="longest allowed function [lines]")
    ap.add_argument("--top", type=int, default=0, help="list the N longest and exit 0")
    args = ap.parse_args()
    found = []
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in (".cpp", ".hpp"):
                for name, first, n in functions(path):
                    found.append((n, f"{path.relative_to(ROOT)}:{first}", name))
    found.sort(reverse=True)
    if args.top:
        for n, where, name in found[: args.top]:
            print(f"{n:5d}  {where}  {name}")
        return 0
    long_ones = [f for f in found if f[0] > args.max]
    for n, where, name in long_ones:
        print(f"{where}: {name} is {n} lines (at most {args.max})")
    print(f"function_lengths: {len(found)} functions, {len(long_ones)} over {args.max} lines",
          file=sys.stderr)
    return 1 if long_ones else 0


if __name__ == "__main__":
    sys.exit(main())
