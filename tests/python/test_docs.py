"""The documented examples run: every ```python and ```sh block of README.md and docs/*.md is
executed here, page by page in the order of the page (the python blocks of a page share one
namespace, as in one interpreter), from the repository root as a reader in a clone would, and the
figures the text claims for them are asserted.

What counts as a claim:
- an expression statement whose comment (on its last line) starts with a number, as in
  `run["theta"].iloc[-1] - 0.5   # 2.4e-4 rad`: the value equals that number to the digits shown;
- an expression statement followed by a comment line holding a Python literal, as in
  `loop.connected` then `# {'plant->controller': [...], ...}`: the value equals it;
- a `print(...)` with such a comment (trailing, or on the next line): what it prints equals the
  comment up to the first ": ", with "..." standing for any text;
- the prose claims listed in PROSE below: the text must be in the page, and the check holds.

A block that cannot run here carries `<!-- test_docs: skip: REASON -->` on the line above it;
test_skipped_blocks_are_few_and_say_why keeps that list short. Files a page writes into the
repository (figures, FMUs, out/...) are removed after it."""
import ast
import contextlib
import io
import math
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tokenize

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SKIP = re.compile(r"<!--\s*test_docs:\s*skip:\s*(.+?)\s*-->")
FENCE = re.compile(r"^\s*```\s*([\w+-]*)")
PYTHON, SHELL = {"python", "py"}, {"sh", "bash", "shell"}
# Modules a page may need that the test environment does not always have (engines installed
# only on some machines): a page whose block imports one that is missing is skipped.
OPTIONAL_MODULES = {"pyfmi", "assimulo", "OMSimulator"}
MAX_SKIPS = 5
# Folders whose new entries a page's blocks leave behind (its outputs) and the test removes.
WATCHED = [ROOT, ROOT / "fmus", ROOT / "out"]


class Block:
    def __init__(self, page, line, lang, code, skip):
        self.page, self.line, self.lang, self.code, self.skip = page, line, lang, code, skip

    def where(self):
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page):
    """The fenced blocks of a page: (line of the opening fence, language, code, skip reason)."""
    lines = page.read_text().splitlines()
    found, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        start, lang = i, m.group(1).lower()
        indent = len(lines[i]) - len(lines[i].lstrip())
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith("```"):
            j += 1
        code = "\n".join(line[indent:] for line in lines[i + 1:j]) + "\n"
        before = next((lines[k] for k in range(start - 1, -1, -1) if lines[k].strip()), "")
        skip = SKIP.search(before)
        found.append(Block(page, start + 1, lang, code, skip.group(1) if skip else None))
        i = j + 1
    return found


def comments(code):
    """{line: comment text} of a block (1-based lines, '#' and blanks stripped)."""
    out = {}
    for tok in tokenize.generate_tokens(io.StringIO(code).readline):
        if tok.type == tokenize.COMMENT:
            out[tok.start[0]] = tok.string.lstrip("#").strip()
    return out


def comment_only_lines(code):
    return {n for n, line in enumerate(code.splitlines(), 1) if line.strip().startswith("#")}


NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def half_unit(text):
    """Half a unit of the last digit of a number as written: '2.4e-4' -> 0.05e-4, '1168' -> 0.5."""
    mantissa, _, exponent = text.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (-decimals + (int(exponent) if exponent else 0))


def check_claim(block, stmt, value, printed, notes):
    """Asserts the claim the comment of `stmt` makes, if it makes one."""
    lines = block.code.splitlines()
    trailing = notes.get(stmt.end_lineno) if stmt.end_lineno not in comment_only_lines(block.code) else None
    following = notes.get(stmt.end_lineno + 1) if stmt.end_lineno + 1 in comment_only_lines(block.code) else None
    where = f"{block.where()} + {stmt.lineno}: {lines[stmt.lineno - 1].strip()}"
    is_print = isinstance(stmt.value, ast.Call) and getattr(stmt.value.func, "id", None) == "print"
    if is_print:
        claim = trailing or following
        if claim is None:
            return None
        claim = claim.split(": ")[0]
        pattern = ".*".join(re.escape(part) for part in claim.split("..."))
        assert re.fullmatch(pattern, printed.strip()), f"{where}\nprints  {printed.strip()!r}\nclaimed {claim!r}"
        return claim
    if trailing and NUMBER.match(trailing):
        text = NUMBER.match(trailing).group(0)
        claimed = float(text)
        assert math.isfinite(float(value)), where
        assert abs(float(value) - claimed) <= half_unit(text) * (1 + 1e-9), f"{where}\nvalue {value!r}, claimed {text}"
        return text
    if following:
        try:
            literal = ast.literal_eval(following)
        except (ValueError, SyntaxError):
            return None
        assert value == literal, f"{where}\nvalue   {value!r}\nclaimed {literal!r}"
        return following
    return None


def run_python(block, namespace):
    """Runs a block statement by statement (so each expression's value and each print's output
    are seen) and asserts the claims of its comments; returns the claims checked."""
    tree = ast.parse(block.code, filename=block.where())
    notes = comments(block.code)
    checked = []
    for stmt in tree.body:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            if isinstance(stmt, ast.Expr):
                code = compile(ast.Expression(stmt.value), f"{block.where()}", "eval")
                value = eval(code, namespace)
            else:
                exec(compile(ast.Module([stmt], type_ignores=[]), f"{block.where()}", "exec"), namespace)
                value = None
        sys.stdout.write(out.getvalue())
        if isinstance(stmt, ast.Expr):
            claim = check_claim(block, stmt, value, out.getvalue(), notes)
            if claim is not None:
                checked.append(claim)
    return checked


# Third-party programs a page's shell block may call, by the folder that has them: a block that
# starts with one that is absent is reported and not run (the pages' other blocks still are).
CHECKERS = pathlib.Path(os.environ.get("FLEXARM_CHECKERS") or ROOT.parent / "shared" / "checkers" / "bin")
OPTIONAL_COMMANDS = {"fmusim": CHECKERS}


def missing_command(block):
    """The optional program a shell block needs that is not installed here, or None."""
    for line in block.code.splitlines():
        words = line.split()
        if words and words[0] in OPTIONAL_COMMANDS and not (OPTIONAL_COMMANDS[words[0]] / words[0]).exists():
            return words[0]
    return None


def run_shell(block):
    env = dict(os.environ)
    venv = ROOT / ".venv" / "bin"
    folders = [str(venv)] + sorted({str(f) for f in OPTIONAL_COMMANDS.values() if f.is_dir()})
    env["PATH"] = os.pathsep.join(folders + [env.get("PATH", "")])
    env["VIRTUAL_ENV"] = str(venv.parent)
    run = subprocess.run(["bash", "-euo", "pipefail", "-c", block.code], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"{block.where()} failed ({run.returncode}):\n{block.code}\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"


def entries():
    return {folder: set(os.listdir(folder)) if folder.is_dir() else set() for folder in WATCHED}


def remove_new(before):
    for folder, names in before.items():
        if not folder.is_dir():
            continue
        for name in set(os.listdir(folder)) - names:
            path = folder / name
            if path in before:  # a watched folder the page made: removed as a whole below
                continue
            shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
    for folder, names in before.items():
        if folder != ROOT and not names and folder.is_dir() and folder.name not in before[ROOT]:
            shutil.rmtree(folder)


# --- Claims made in the prose around a block, not in its comments: (page, text the page says, a
# line of the block the claim is about, check run on the page's namespace right after that block).

def _angular_momentum(ns):
    r = ns["r"]
    at_half = float(np.interp(0.5, r["time"], r["angular_momentum"]))
    after = np.abs(r["angular_momentum"][r["time"] >= 1.0]).max()
    assert abs(at_half - 0.5) < 1e-9 and after < 1e-9, (at_half, after)


def _me_within(ns):
    assert abs(ns["me"]["theta"][-1] - ns["r"]["theta"][-1]) < 1e-9


def _unstable_rows(ns):
    table = ns["table"]
    bad = (table["J_h"] == 0) & (table["law"].isin([2, "composite"]))
    assert bad.sum() == 2, table[["J_h", "m_payload", "law", "status", "stable"]]
    assert not table.loc[bad, "stable"].any()
    assert table.loc[~bad, "stable"].all()


def _paper_loop(ns):
    m = ns["m"]
    assert abs(m["delta1_peak"] - -0.027) / 0.027 < 0.05 and abs(m["rise_time"] - 0.803) / 0.803 < 0.05


PROSE = [
    ("docs/user-guide.md", "0.5 at t = 0.5 s, 0 again from t = 1 s", 'output=["theta", "delta[1]", "angular_momentum"]', _angular_momentum),
    ("docs/user-guide.md", "within 1e-9 rad of the\nco-simulation run", 'fmi_type="ModelExchange"', _me_within),
    ("docs/user-guide.md", "`stable` is False, the others are unaffected",
     'laws=("computed_torque", "composite"), steps=(2e-4,)', _unstable_rows),
    ("README.md", "The paper prints -0.027 m and 0.803 s.", 'm = flexarm.metrics(run)', _paper_loop),
]


def _has_text(page, text):
    squash = lambda s: " ".join(s.split())  # noqa: E731
    return squash(text) in squash(page.read_text())


def runnable_blocks(page):
    return [b for b in blocks(page) if b.lang in PYTHON | SHELL]


@pytest.mark.parametrize("page", [p for p in PAGES if runnable_blocks(p)], ids=lambda p: str(p.relative_to(ROOT)))
def test_the_page_s_blocks_run_and_their_figures_hold(page):
    runnable = runnable_blocks(page)
    namespace = {"__name__": "__docs__"}
    prose = [(text, line, check) for where, text, line, check in PROSE if ROOT / where == page]
    for text, line, _ in prose:
        assert _has_text(page, text), f"{page.relative_to(ROOT)} no longer says {text!r}: update PROSE"
        assert sum(line in b.code for b in runnable) == 1, f"no one block of {page.name} holds {line!r}"
    before = entries()
    checked = []
    try:
        for block in runnable:
            if block.skip:
                continue
            if block.lang in SHELL:
                absent = missing_command(block)
                if absent:
                    print(f"{block.where()}: not run: {absent} is not installed here ({OPTIONAL_COMMANDS[absent]})")
                    continue
                run_shell(block)
                continue
            try:
                checked += run_python(block, namespace)
            except ModuleNotFoundError as e:
                if e.name in OPTIONAL_MODULES:
                    pytest.skip(f"{block.where()} needs {e.name}, which is not installed here")
                raise
            for text, line, check in prose:
                if line in block.code:
                    check(namespace)
                    checked.append(text)
        assert len(checked) >= len(prose)
    finally:
        remove_new(before)
    print(f"{page.relative_to(ROOT)}: {len(runnable)} blocks, claims checked: {checked}")


def test_skipped_blocks_are_few_and_say_why():
    skipped = [b for page in PAGES for b in blocks(page) if b.skip]
    for b in skipped:
        assert len(b.skip) > 20, f"{b.where()}: the reason is too short: {b.skip!r}"
        assert b.lang in PYTHON | SHELL, f"{b.where()}: a skip marker on a block that would not run anyway"
    assert len(skipped) <= MAX_SKIPS, [b.where() for b in skipped]


def test_the_claim_rules_catch_a_wrong_figure():
    """The checker itself: a figure off by more than its last digit fails, one within passes."""
    page = ROOT / "README.md"
    good = Block(page, 1, "python", "x = 2.44e-4\nx   # 2.4e-4 rad\nprint('a 1168 b')   # a ... b: why\n", None)
    assert run_python(good, {}) == ["2.4e-4", "a ... b"]
    for code in ("x = 2.46e-4\nx   # 2.4e-4 rad\n", "print('1169 rad/s')   # 1168 rad/s\n",
                 "x = {'a': [1]}\nx\n# {'a': [2]}\n"):
        with pytest.raises(AssertionError):
            run_python(Block(page, 1, "python", code, None), {})
