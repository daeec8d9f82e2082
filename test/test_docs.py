"""The README and docs/: every shell command is run here or marked as not run, every link resolves.

A command is a line of a fenced ```bash, ```sh or ```console block (continuation lines joined;
in a console block, the lines after ``$ ``).  It is either run, in a temporary directory holding
the repository's ``config/``, ``msg_examples/`` and ``tools/``, with the venv's ``bin`` first on
PATH, a timeout, and exit status 0 asserted (plus what is cheap to check of its output: JSON that
parses, a usage text, the PNG or output file it names), or it is marked as not run with a reason:
``<!-- not run: reason -->`` on the line before its block, or ``# not run: reason`` at the end of
the line.  An unmarked command that is not run fails, so a command added to the docs cannot go
untested.  The Quick start's two commands are marked: ``.ci/run`` runs the second verbatim
(test_repo.py checks that), and test_demo.py runs the demo on a short bag.
"""
import json
import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELLS = ("bash", "sh", "console")
FENCE = re.compile(r"^(\s*)```\s*([\w+-]*)\s*$")
NOT_RUN_BLOCK = re.compile(r"^\s*<!--\s*not run:\s*(\S.*?)\s*-->\s*$")
NOT_RUN_LINE = re.compile(r"#\s*not run:\s*(\S.*)$")
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")
TIMEOUT_S = 300
HELP = re.compile(r"^rotor-twin(?: [a-z][a-z-]*)? --help$")



@dataclass(frozen=True)
class Command:
    page: str          # path relative to the repository
    line: int          # 1-based line of the command's first line
    text: str          # the command, continuation lines joined
    not_run: str       # the reason it is not run, or ""


def _rel(path):
    return str(path.relative_to(ROOT))


def commands(path, root=ROOT):
    """Every shell command of a Markdown page, with its not-run reason if it has one."""
    lines = path.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        lang, start = m.group(2).lower(), i
        j = i + 1
        while j < len(lines) and not FENCE.match(lines[j]):
            j += 1
        if lang in SHELLS:
            prev = lines[start - 1] if start > 0 else ""
            mark = NOT_RUN_BLOCK.match(prev)
            block_reason = mark.group(1) if mark else ""
            body = lines[start + 1:j]
            k = 0
            while k < len(body):
                first = k
                text = body[k].rstrip()
                if lang == "console":
                    if not text.lstrip().startswith("$ "):
                        k += 1
                        continue
                    text = text.lstrip()[2:]
                while text.endswith("\\") and k + 1 < len(body):
                    k += 1
                    text = text[:-1].rstrip() + " " + body[k].strip()
                k += 1
                stripped = text.strip()
                if not stripped or stripped.startswith("#"):
                    continue
                line_mark = NOT_RUN_LINE.search(stripped)
                reason = line_mark.group(1) if line_mark else block_reason
                out.append(Command(str(path.relative_to(root)), start + 2 + first, stripped, reason))
        i = j + 1
    return out


ALL = [c for p in PAGES for c in commands(p)]
TO_RUN = [c for c in ALL if not c.not_run]


def _once(cmds):
    """The commands to run: a command already run on an earlier page is not run again, unless it
    writes a file (``--out``) that a later command of its page may read."""
    seen, out = set(), []
    for c in cmds:
        if c.text in seen and "--out" not in shlex.split(c.text):
            continue
        seen.add(c.text)
        out.append(c)
    return out


def _env():
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("MPLBACKEND", "Agg")
    return env


def _workdir(tmp_path, page):
    d = tmp_path / page.replace("/", "_")
    d.mkdir()
    for name in ("config", "msg_examples", "tools"):
        (d / name).symlink_to(ROOT / name, target_is_directory=True)
    return d


def _check_output(cmd, r, cwd):
    """What is cheap to check of a command's result, beyond its exit status; '' when all is well."""
    where = f"{cmd.page}:{cmd.line}: {cmd.text}"
    if r.returncode != 0:
        return f"{where}: exit status {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    words = shlex.split(cmd.text)
    if "--json" in words:
        try:
            json.loads(r.stdout)
        except ValueError as exc:
            return f"{where}: --json printed no JSON ({exc}): {r.stdout[:300]!r}"
    for opt in ("--png", "--out"):
        if opt in words and words.index(opt) + 1 < len(words):
            target = cwd / words[words.index(opt) + 1]
            if not target.exists() or (target.is_file() and target.stat().st_size == 0):
                return f"{where}: {opt} {target.name} was not written"
    return ""


def _run_help(cmds, cwd):
    """``rotor-twin [command] --help`` lines, in one interpreter (each through the console entry point)."""
    code = ("import contextlib, io, json, sys\n"
            "from rotor_twin.entry import cli\n"
            "out = []\n"
            "for argv in json.loads(sys.argv[1]):\n"
            "    buf = io.StringIO()\n"
            "    sys.argv = ['rotor-twin', *argv]\n"
            "    try:\n"
            "        with contextlib.redirect_stdout(buf):\n"
            "            cli()\n"
            "        code = 0\n"
            "    except SystemExit as exc:\n"
            "        code = exc.code or 0\n"
            "    out.append([code, buf.getvalue()])\n"
            "print(json.dumps(out))\n")
    argvs = [shlex.split(c.text)[1:] for c in cmds]
    r = subprocess.run([sys.executable, "-c", code, json.dumps(argvs)], capture_output=True, text=True, cwd=cwd,
                       env=_env(), timeout=TIMEOUT_S)
    assert r.returncode == 0, r.stderr[-2000:]
    problems = []
    for c, (code_, text) in zip(cmds, json.loads(r.stdout.splitlines()[-1])):
        if code_ != 0 or "usage: " not in text:
            problems.append(f"{c.page}:{c.line}: {c.text}: exit {code_}, no usage text")
    return problems


def _run_page(page, cmds, tmp_path):
    cwd = _workdir(tmp_path, page)
    helps = [c for c in cmds if HELP.match(c.text)]
    problems = _run_help(helps, cwd) if helps else []
    for c in cmds:
        if c in helps:
            continue
        try:
            r = subprocess.run(["bash", "-c", c.text], capture_output=True, text=True, cwd=cwd, env=_env(),
                               timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            problems.append(f"{c.page}:{c.line}: {c.text}: no exit within {TIMEOUT_S} s")
            continue
        problem = _check_output(c, r, cwd)
        if problem:
            problems.append(problem)
    return problems


def test_the_pages_have_commands_and_the_parser_finds_them():
    """The extraction itself: the Quick start's two lines are found, and marked."""
    readme = [c for c in ALL if c.page == "README.md"]
    quick = [c for c in readme if "pip install" in c.text]
    assert len(quick) == 2 and all(c.not_run for c in quick), quick
    assert len(TO_RUN) >= 20, len(TO_RUN)


def test_parser_on_a_constructed_page(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("text\n<!-- not run: slow -->\n```bash\na --x \\\n    --y\n# a comment\nb\n```\n"
                    "```sh\nc  # not run: needs a robot\nd\n```\n```console\n$ e --json\noutput\n```\n"
                    "```python\nnot_a_command()\n```\n")
    found = [(c.line, c.text, c.not_run) for c in commands(page, tmp_path)]
    assert found == [(4, "a --x --y", "slow"), (7, "b", "slow"), (10, "c  # not run: needs a robot", "needs a robot"),
                     (11, "d", ""), (14, "e --json", "")]


def test_every_command_is_run_or_marked(tmp_path):
    """Run every unmarked command of the README and docs/ (pages two at a time); all must exit 0."""
    by_page = {}
    for c in _once(TO_RUN):
        by_page.setdefault(c.page, []).append(c)
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda item: _run_page(item[0], item[1], tmp_path), by_page.items()))
    problems = [p for r in results for p in r]
    assert not problems, "\n\n".join(problems)


def _slug(heading):
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[`*_]{2,}|`", "", heading.strip().lower())
    text = "".join(ch for ch in text if ch.isalnum() or ch in " -_")
    return text.replace(" ", "-")


def _anchors(path):
    out, fenced = set(), False
    for line in path.read_text().splitlines():
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced and line.startswith("#"):
            out.add(_slug(line.lstrip("#")))
    return out


def test_every_relative_link_points_to_a_file_and_heading():
    problems = []
    for page in PAGES:
        fenced = False
        for n, line in enumerate(page.read_text().splitlines(), 1):
            if FENCE.match(line):
                fenced = not fenced
            if fenced:
                continue
            for target in LINK.findall(line):
                if re.match(r"^[a-z]+:", target):
                    continue                     # http:, https:, mailto:
                file, _, anchor = target.partition("#")
                dest = (page.parent / file).resolve() if file else page
                rel = os.path.relpath(dest, ROOT)
                if not dest.exists():
                    problems.append(f"{_rel(page)}:{n}: {target}: no such file")
                    continue
                if anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                    problems.append(f"{_rel(page)}:{n}: {target}: no heading #{anchor} in {rel}")
    assert not problems, "\n".join(problems)


def test_readme_fits_on_a_page():
    n = len((ROOT / "README.md").read_text().splitlines())
    assert n <= 250, f"README.md has {n} lines; the rest belongs in docs/"


def test_parameter_tables_are_generated_from_the_settings():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import param_tables
    finally:
        sys.path.remove(str(ROOT / "tools"))
    documented = param_tables.documented((ROOT / "docs" / "ros2.md").read_text())
    assert documented is not None, "docs/ros2.md lost the param_tables markers"
    assert documented == param_tables.markdown(), "docs/ros2.md: run python tools/param_tables.py --write"


def test_no_text_sends_the_reader_to_an_issue_note():
    """Users have no issue notes: no page, docstring or comment may send them to one."""
    pattern = re.compile(r"issue(?:'s)? notes?\b|\bsee the note\b", re.I)
    here = Path(__file__).resolve()
    files = [*PAGES, *(p for d in ("rotor_twin", "test", "tools") for p in (ROOT / d).rglob("*.py"))]
    hits = [f"{_rel(p)}:{n}: {line.strip()}" for p in files if p.resolve() != here
            for n, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not hits, "\n".join(hits)


@pytest.mark.parametrize("page", [_rel(p) for p in PAGES])
def test_every_not_run_mark_gives_a_reason(page):
    for c in (c for c in ALL if c.page == page and c.not_run):
        assert len(c.not_run.split()) >= 2, f"{c.page}:{c.line}: 'not run' needs a reason, got {c.not_run!r}"
