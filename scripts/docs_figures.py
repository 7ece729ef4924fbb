#!/usr/bin/env python3
"""Writes the measured figures of README.md and docs/**/*.md from their result files, and checks
that the text of every figure is what its file gives.

  python3 scripts/docs_figures.py --check   # exit 1 listing every figure that differs (the default)
  python3 scripts/docs_figures.py --write   # rewrite every marked figure and block from its file
  python3 scripts/docs_figures.py --list    # every figure: where, from which file and key, value

Standard library only (any python3). Markers are HTML comments, invisible on GitHub:

  <!--fig FILE EXPR [FORMAT] [xSCALE]-->0.1931<!--/fig-->     an inline figure (one line)
  <!--figs FILE [BASE]-->                                     FILE (and BASE) for those below
  <!--figblock NAME FILE [FILE...]-->                         a block rendered by the function
  ...                                                         NAME of BLOCKS below, from the
  <!--/figblock-->                                            files (lines of their own)

FILE is a .json path relative to docs/results/ or, when there is no such file, to the repository
root (`public_split/report.json`, `bench/results.json`). It may be left out of a `fig` marker
(its first word then does not end in .json); the figure then comes from the FILE of the nearest
`figs` marker before it in the same document (above it, or earlier on its line: a `figs`
marker holds from where it stands), and its EXPR is read inside that marker's BASE key path
when it has one (`<!--figs families/families.json [family=public_split,etcs=paper]-->` at the
start of a table row or cell, then `<!--fig full_over_oracle .3f-->`). A `fig` marker that
names its FILE reads from the top of that file.

EXPR is a key path, or arithmetic over key paths, without spaces:
  average.full.vrmse_mean           keys separated by dots
  etcs[0].name, figures.train[-1]   a list element by index
  raw[case=mm1024_t1,impl=dvlinit]  the first element of a list whose keys have these values
  etcs[*].methods.full.vrmse_mean   every element of a list (or value of an object): a list
  [*etcs=check].coverage_2sigma.b_y every element whose keys have these values: a list
  ["calibration window"].svd        a key with spaces or other characters, in brackets
  average.full.vrmse_mean/average.oracle.vrmse_mean, (a-b)/b*100, 1-x
  min(...), max(...), abs(...), mean(...), sum(...), len(...)   (on lists, elementwise with + - * /)
  runs[*].executions/reliability/fuzz_2026-12-15.json:runs[*].executions   OTHER.json:path reads
                                    another file
FORMAT is a Python format spec (`.4f`, `,.0f`, `+.1f`, `d`), `WORD/WORD` for a true/false
value (`yes/no`, `met/missed`), or `s` (the value as text, the default); `.0e` writes 1e-4 (no
leading zeros in the exponent); a list is formatted element by element and joined by ", ".
xSCALE multiplies a number first (`x100` for a fraction shown in %, `x1000` for m/s in mm/s).

Fenced code blocks and `code spans` are not read, so markers can be shown in the docs; a complete
marker (`<!--fig ...-->` with its text and closing) inside a code span is an error, since its
figure would never be filled.

--check prints, per line `doc:line: ...`, every figure whose text differs from its file
(expected, found), every marker whose file or key is missing or whose expression is wrong, and
every block whose text differs from what its function renders; exit 1 when there is any.
--write puts every value in and prints what it changed (doc, line, old text, new text); markers
that cannot be evaluated are left as they are and listed (exit 1).

To add a figure: write the number as it stands in the text, wrap it in `<!--fig FILE EXPR
FORMAT-->...<!--/fig-->`, run --check (it says what the file gives), then --write. A figure
with no result file yet gets one under docs/results/ (the figures as measured, `command`: what
produced them, `recorded`: where they come from)."""
import argparse
import json
import math
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"

INLINE = re.compile(r"<!--fig\s+(?P<spec>[^>]*?)\s*-->(?P<text>.*?)<!--/fig-->")
DEFAULT = re.compile(r"<!--figs\s+(?P<file>\S+)(?:\s+(?P<base>(?:[^\s\[>]|\[[^\]]*\])+))?\s*-->")
OPENING = re.compile(r"<!--(?:fig|figs|figblock)\b")
BLOCK_BEGIN = re.compile(r"^\s*<!--figblock\s+(?P<name>\w+)(?P<files>(?:\s+\S+)*?)\s*-->\s*$")
BLOCK_END = re.compile(r"^\s*<!--/figblock-->\s*$")
SPEC_WORD = re.compile(r"(?:[^\s\[]|\[[^\]]*\])+")
SCALE = re.compile(r"^x(?P<k>[0-9.eE+-]+)$")
PATH = r"(?:[A-Za-z_]\w*|\[[^\]]*\])(?:\.\w+|\[[^\]]*\])*"
TOKEN = re.compile(
    r"\s*(?:(?P<num>\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)"
    r"|(?P<xref>[\w.-]+(?:/[\w.-]+)*\.json:" + PATH + ")"
    r"|(?P<path>" + PATH + ")"
    r"|(?P<op>[-+*/(),]))")


class FigureError(Exception):
    """A marker that cannot be evaluated: a missing file or key, a bad expression or format."""


def docs():
    """README.md and every .md under docs/, in a stable order."""
    return [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))


def rel(path):
    return str(path.relative_to(ROOT))


class Sources:
    """The result files, each read once."""

    def __init__(self):
        self.cache = {}

    def path(self, name):
        for base in (RESULTS, ROOT):
            if (base / name).is_file():
                return base / name
        raise FigureError(f"{name}: no such result file (under docs/results/ or the repository)")

    def exists(self, name):
        return any((base / name).is_file() for base in (RESULTS, ROOT))

    def load(self, name):
        if name not in self.cache:
            path = self.path(name)
            try:
                self.cache[name] = json.loads(path.read_text(encoding="utf-8"))
            except ValueError as e:
                raise FigureError(f"{rel(path)}: not valid JSON: {e}") from None
        return self.cache[name]


# --- key paths and expressions ---------------------------------------------------------------

def split_path(path):
    """`a.b[0]["c d"]` -> ['a', 'b', ('[', '0'), ('[', 'c d')]."""
    parts = []
    for m in re.finditer(r"\[(?P<br>[^\]]*)\]|\.?(?P<key>\w+)", path):
        if m.group("br") is not None:
            parts.append(("[", m.group("br").strip().strip("'\"")))
        else:
            parts.append(m.group("key"))
    return parts


def matching(items, conditions, path):
    """The objects of a list whose keys have the values of `k=v,k2=v2`."""
    wanted = [c.split("=", 1) for c in conditions.split(",")]
    if any(len(w) != 2 for w in wanted):
        raise FigureError(f"{path}: '{conditions}': expected k=v[,k=v...]")
    found = [item for item in items if isinstance(item, dict)
             and all(str(item.get(k.strip())) == v.strip() for k, v in wanted)]
    if not found:
        raise FigureError(f"{path}: no element with {conditions}")
    return found


def select(items, conditions, path):
    """The first object of a list whose keys have the values of `k=v,k2=v2`."""
    return matching(items, conditions, path)[0]


def step(value, part, path):
    """One part of a key path applied to a value."""
    if isinstance(part, str):
        part = ("[", part)
    sel = part[1]
    if isinstance(value, list):
        if re.fullmatch(r"-?\d+", sel):
            i = int(sel)
            if -len(value) <= i < len(value):
                return value[i]
            raise FigureError(f"{path}: index {i} out of a list of {len(value)}")
        if "=" in sel:
            return select(value, sel, path)
        raise FigureError(f"{path}: '{sel}' on a list (expected an index or k=v)")
    if isinstance(value, dict):
        if sel in value:
            return value[sel]
        raise FigureError(f"{path}: key '{sel}' not found (keys: {', '.join(list(value)[:12])})")
    raise FigureError(f"{path}: '{sel}' on a {type(value).__name__}")


def resolve(value, parts, path):
    """The value at a key path; `[*]` maps the rest of the path over a list or object."""
    for i, part in enumerate(parts):
        if isinstance(part, tuple) and part[1].startswith("*"):
            items = value if isinstance(value, list) else list(value.values()) \
                if isinstance(value, dict) else None
            if items is None:
                raise FigureError(f"{path}: [{part[1]}] on a {type(value).__name__}")
            if part[1] != "*":
                items = matching(items, part[1][1:], path)
            return [resolve(v, parts[i + 1:], path) for v in items]
        value = step(value, part, path)
    return value


def arith(op, a, b):
    """+ - * / on numbers, elementwise on lists (a number is broadcast)."""
    if isinstance(a, list) or isinstance(b, list):
        n = len(a) if isinstance(a, list) else len(b)
        a = a if isinstance(a, list) else [a] * n
        b = b if isinstance(b, list) else [b] * n
        if len(a) != len(b):
            raise FigureError(f"lists of {len(a)} and {len(b)} in '{op}'")
        return [arith(op, x, y) for x, y in zip(a, b)]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b)):
        raise FigureError(f"'{op}' on {type(a).__name__} and {type(b).__name__}")
    if op == "/":
        if b == 0:
            raise FigureError("division by zero")
        return a / b
    return a + b if op == "+" else a - b if op == "-" else a * b


def flat(values):
    """A list of lists as one list (min, max, sum, mean and len see every number); null, a term
    a method does not estimate, is left out."""
    if not isinstance(values, list):
        return [] if values is None else [values]
    return [x for v in values for x in flat(v)]


def absolute(value):
    if isinstance(value, list):
        return [absolute(v) for v in value]
    return None if value is None else abs(value)


FUNCTIONS = {"min": lambda v: min(flat(v)), "max": lambda v: max(flat(v)),
             "sum": lambda v: sum(flat(v)), "len": lambda v: len(flat(v)),
             "mean": lambda v: sum(flat(v)) / len(flat(v)), "abs": absolute}


class Expression:
    """A recursive-descent evaluator of EXPR against a result file (FILE:path reads others)."""

    def __init__(self, text, data, sources):
        self.text, self.data, self.sources, self.tokens, self.i = text, data, sources, [], 0
        pos = 0
        while pos < len(text):
            m = TOKEN.match(text, pos)
            if not m or m.end() == pos:
                raise FigureError(f"'{text}': cannot read from '{text[pos:]}'")
            self.tokens += self.split_xref(m.group(m.lastgroup)) if m.lastgroup == "xref" \
                else [(m.lastgroup, m.group(m.lastgroup))]
            pos = m.end()

    def split_xref(self, text):
        """`a.b/dir/f.json:c` (or `a.b-dir/f.json:c`) is a path divided by (minus) another file's
        value when dir/f.json exists and a.b/dir/f.json does not."""
        name = text.split(".json:", 1)[0] + ".json"
        if not self.sources.exists(name):
            for i in [i for i, c in enumerate(name) if c in "/-"]:
                if re.fullmatch(PATH, text[:i]) and self.sources.exists(name[i + 1:]):
                    return [("path", text[:i]), ("op", text[i]), ("xref", text[i + 1:])]
        return [("xref", text)]

    def peek(self):
        return self.tokens[self.i] if self.i < len(self.tokens) else (None, None)

    def take(self, op=None):
        tok = self.peek()
        if tok[0] is None or (op is not None and tok != ("op", op)):
            raise FigureError(f"'{self.text}': expected {op or 'more'} at token {self.i + 1}")
        self.i += 1
        return tok

    def value(self):
        v = self.sum()
        if self.peek()[0] is not None:
            raise FigureError(f"'{self.text}': unexpected '{self.peek()[1]}'")
        return v

    def sum(self):
        v = self.product()
        while self.peek() in (("op", "+"), ("op", "-")):
            v = arith(self.take()[1], v, self.product())
        return v

    def product(self):
        v = self.unary()
        while self.peek() in (("op", "*"), ("op", "/")):
            v = arith(self.take()[1], v, self.unary())
        return v

    def unary(self):
        if self.peek() == ("op", "-"):
            self.take()
            return arith("*", -1, self.unary())
        return self.atom()

    def atom(self):
        kind, text = self.take()
        if kind == "num":
            return float(text) if any(c in text for c in ".eE") else int(text)
        if kind == "op" and text == "(":
            v = self.sum()
            self.take(")")
            return v
        if kind == "path" and text in FUNCTIONS and self.peek() == ("op", "("):
            self.take("(")
            args = [self.sum()]
            while self.peek() == ("op", ","):
                self.take()
                args.append(self.sum())
            self.take(")")
            arg = args[0] if len(args) == 1 else args
            try:
                return FUNCTIONS[text](arg)
            except (TypeError, ValueError, ZeroDivisionError) as e:
                raise FigureError(f"'{self.text}': {text}(): {e}") from None
        if kind == "path":
            return resolve(self.data, split_path(text), text)
        if kind == "xref":
            name, path = text.split(".json:", 1)
            return resolve(self.sources.load(name + ".json"), split_path(path), text)
        raise FigureError(f"'{self.text}': unexpected '{text}'")


def render(value, fmt, scale):
    """The text of a value: scaled, formatted, a list joined by ', '."""
    if isinstance(value, list):
        return ", ".join(render(v, fmt, scale) for v in value)
    if value is None:
        raise FigureError("the value is null")
    if scale is not None:
        value = arith("*", value, scale)
    if "/" in (fmt or "") or isinstance(value, bool):
        words = (fmt or "").split("/")
        if not isinstance(value, bool) or len(words) != 2:
            raise FigureError(f"format '{fmt}' of {value!r} (WORD/WORD is for a true/false value)")
        return words[0] if value else words[1]
    if fmt in (None, "s"):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    try:
        text = format(value, fmt)
        if fmt[-1:] in ("e", "E"):  # 1e-04 -> 1e-4, as the docs write it
            text = re.sub(r"([eE][-+]?)0+(\d)", r"\1\2", text)
        return text
    except (ValueError, TypeError) as e:
        raise FigureError(f"format '{fmt}' of {repr(value)[:60]}: {e}") from None


# --- markers ----------------------------------------------------------------------------------

class Figure:
    """One inline marker: where it is, what it asks for and the text it wraps."""

    def __init__(self, doc, line, spec, text, default):
        self.doc, self.line, self.spec, self.text = doc, line, spec, text
        self.error, self.base = None, ""
        words = SPEC_WORD.findall(spec)
        if words and words[0].endswith(".json"):
            self.file = words.pop(0)
        else:
            self.file, self.base = default
        self.expr = words.pop(0) if words else ""
        self.fmt, self.scale = None, None
        for w in words:
            m = SCALE.match(w)
            if m:
                self.scale = float(m.group("k"))
            elif self.fmt is None:
                self.fmt = w
            else:
                self.error = f"marker '{spec}': more than one format ('{self.fmt}', '{w}')"
        if self.file is None:
            self.error = f"marker '{spec}': no FILE, and no <!--figs FILE--> above it"
        elif not self.expr:
            self.error = f"marker '{spec}': no key"

    def where(self):
        return f"{rel(self.doc)}:{self.line}"

    def expected(self, sources):
        if self.error:
            raise FigureError(self.error)
        data = sources.load(self.file)
        try:
            if self.base:
                data = resolve(data, split_path(self.base), self.base)
            value = Expression(self.expr, data, sources).value()
            return render(value, self.fmt, self.scale)
        except FigureError as e:
            raise FigureError(f"{self.file}{' ' + self.base if self.base else ''}: {e}") from None

    def source(self):
        """FILE and the key path as one would write them in full."""
        return f"{self.file} {self.base + ': ' if self.base else ''}{self.expr}"


CODE_SPAN = re.compile(r"(`+)(.+?)\1")


def mask_code(line):
    """The line with its `code spans` blanked (same length), so markers there are not read."""
    return CODE_SPAN.sub(lambda m: " " * len(m.group(0)), line)


def scan(doc, lines):
    """The inline figures, blocks and marker errors of one document (lines without newlines)."""
    figures, blocks, errors = [], [], []
    default, fence, block = (None, ""), None, None
    for n, line in enumerate(lines, 1):
        fm = re.match(r"^\s*(`{3,}|~{3,})", line)
        if fence:
            fence = None if fm and fm.group(1)[0] == fence[0] and len(fm.group(1)) >= len(fence) \
                else fence
            continue
        if fm:
            fence = fm.group(1)
            continue
        if block is not None:
            if BLOCK_END.match(line):
                block["end"] = n
                blocks.append(block)
                block = None
            continue
        m = BLOCK_BEGIN.match(line)
        if m:
            block = {"doc": doc, "line": n, "name": m.group("name"),
                     "files": m.group("files").split(), "end": None}
            continue
        masked = mask_code(line)
        for span in CODE_SPAN.finditer(line):
            if INLINE.search(span.group(2)):  # shown, never filled: a figure gone unread
                errors.append(f"{rel(doc)}:{n}: a complete fig marker inside a code span is not "
                              f"read (take it out of the backticks): {span.group(0)[:120]}")
        found = 0
        marks = sorted([(m.start(), "figs", m) for m in DEFAULT.finditer(masked)]
                       + [(m.start(), "fig", m) for m in INLINE.finditer(masked)],
                       key=lambda x: x[0])
        for _, kind, m in marks:  # in the order of the line: a figs marker holds from where it is
            found += 1
            if kind == "figs":
                default = (m.group("file"), m.group("base") or "")
            else:
                text = line[m.start("text"):m.end("text")]
                figures.append((Figure(doc, n, m.group("spec"), text, default), m))
        if len(OPENING.findall(masked)) != found or BLOCK_END.match(line):
            errors.append(f"{rel(doc)}:{n}: a marker that is not closed on its line or not "
                          f"understood: {line.strip()[:120]}")
    if block is not None:
        errors.append(f"{rel(doc)}:{block['line']}: <!--figblock {block['name']}--> without "
                      f"<!--/figblock-->")
    return figures, blocks, errors


# --- blocks -----------------------------------------------------------------------------------

def flops_table(bench):
    """PERFORMANCE.md: parameters and FLOPs per window of both networks (bench/results.json)."""
    rows = ["| network | parameters | forward FLOPs / window (layer formula, Python) "
            "| forward FLOPs / window executed by dvlinit | training FLOPs / window (dvlinit) |",
            "|---|---|---|---|---|"]
    for key, name in (("resalignnet", "ResAlignNet"), ("dcnet", "DCNet")):
        net = bench["flops"][key]
        rows.append(f"| {name} ({len(net['layers'])} layers counted) | {net['parameters']:,} "
                    f"| {net['forward_flops']:,} | {net['forward_flops_executed']:,} "
                    f"| {net['train_flops_executed']:,} |")
    return rows


BLOCKS = {"flops_table": flops_table}


def block_lines(block, sources):
    """The lines a block's function renders from its files."""
    if block["name"] not in BLOCKS:
        raise FigureError(f"no block function '{block['name']}' (known: {', '.join(BLOCKS)})")
    data = [sources.load(f) for f in block["files"]]
    try:
        return list(BLOCKS[block["name"]](*data))
    except (KeyError, IndexError, TypeError) as e:
        raise FigureError(f"block {block['name']}: {type(e).__name__} {e} in its files") from None


# --- the three modes --------------------------------------------------------------------------

def figure_messages(doc, lines, figures, sources, write):
    """(line, column, kind, text) of every inline figure: 'list', 'change' or 'problem'; with
    write, the changed figures are put into lines (right to left, so columns stay right)."""
    out = []
    for fig, m in reversed(figures):
        col = m.start()
        try:
            want = fig.expected(sources)
        except FigureError as e:
            out.append((fig.line, col, "problem", f"{fig.where()}: {e}"))
            continue
        scale = "" if fig.scale is None else f" x{fig.scale:g}"
        out.append((fig.line, col, "list", f"{fig.where()}: {fig.source()} {fig.fmt or 's'}{scale}"
                                           f" = {want}"))
        if want == fig.text:
            continue
        if write:
            line = lines[fig.line - 1]
            lines[fig.line - 1] = line[:m.start("text")] + want + line[m.end("text"):]
            out.append((fig.line, col, "change",
                        f"{fig.where()}: '{fig.text}' -> '{want}' ({fig.source()})"))
        else:
            out.append((fig.line, col, "problem", f"{fig.where()}: {fig.source()}: expected "
                                                  f"'{want}', found '{fig.text}'"))
    return out


def block_messages(doc, lines, blocks, sources, write):
    """The same for the blocks (bottom up, so that line numbers above stay right)."""
    out = []
    for block in reversed(blocks):
        n, where = block["line"], f"{rel(doc)}:{block['line']}"
        try:
            want = block_lines(block, sources)
        except FigureError as e:
            out.append((n, 0, "problem", f"{where}: {e}"))
            continue
        out.append((n, 0, "list", f"{where}: block {block['name']} {' '.join(block['files'])} "
                                  f"({len(want)} lines)"))
        have = lines[n:block["end"] - 1]
        if want == have:
            continue
        if write:
            lines[n:block["end"] - 1] = want
            out.append((n, 0, "change", f"{where}: block {block['name']} rewritten"))
        else:
            i = next((i for i, (a, b) in enumerate(zip(want, have)) if a != b),
                     min(len(want), len(have)))
            out.append((n, 0, "problem", f"{where}: block {block['name']} differs from its files, "
                        f"first at line {n + 1 + i}: expected "
                        f"'{want[i] if i < len(want) else '(end)'}', found "
                        f"'{have[i] if i < len(have) else '(end)'}'"))
    return out


def process(doc, sources, write):
    """Checks (or rewrites) one document: its messages by kind, in the order of the document,
    and how many figures and blocks it has."""
    lines = doc.read_text(encoding="utf-8").split("\n")
    figures, blocks, errors = scan(doc, lines)
    # Figures first (a figure changes its line only), then the blocks from the bottom up (a block
    # may change the line count below it).
    out = figure_messages(doc, lines, figures, sources, write)
    out += block_messages(doc, lines, blocks, sources, write)
    if write and any(kind == "change" for _, _, kind, _ in out):
        doc.write_text("\n".join(lines), encoding="utf-8")
    out.sort(key=lambda x: (x[0], x[1]))
    by_kind = {k: [text for _, _, kind, text in out if kind == k] for k in ("list", "change")}
    by_kind["problem"] = errors + [text for _, _, kind, text in out if kind == "problem"]
    return by_kind, len(figures) + len(blocks)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="exit 1 listing every figure that "
                      "differs from its file (the default)")
    mode.add_argument("--write", action="store_true", help="rewrite every figure from its file")
    mode.add_argument("--list", action="store_true", help="print every figure and its value")
    parser.add_argument("docs", nargs="*", type=pathlib.Path,
                        help="documents (default: README.md and docs/**/*.md)")
    args = parser.parse_args()
    sources = Sources()
    problems, count = [], 0
    for doc in [d.resolve() for d in args.docs] or docs():
        msgs, n = process(doc, sources, args.write)
        count += n
        problems += msgs["problem"]
        for line in msgs["list"] if args.list else msgs["change"] if args.write else []:
            print(line)
    for line in problems:
        print(line, file=sys.stderr)
    verb = "wrote" if args.write else "checked"
    print(f"docs_figures: {verb} {count} figures and blocks"
          f"{f', {len(problems)} problems' if problems else ''}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # --list | head
        sys.exit(0)
