"""The documentation's code runs: every fenced ``python`` and ``bash`` block of README.md,
docs/*.md and config/README.md, read from the Markdown when the tests are collected, runs
against the tiny preset's finished tree (``tiny_ref``, tests/conftest.py), so a renamed
column, function, option or file fails here and not in a user's hands.

Each block runs in its own copy of that tree (with the checkout's Makefile, pyproject.toml
and assets/), its commands in order, so a file one command writes is there for the next.

- A ``yaml`` block whose first line is a comment naming a file (``# my.yaml``) is that file:
  it is written into the copy of every block of its document.
- A ``python`` block runs as an interactive session would: the value of each top-level
  expression is shown (its repr), so a lazy query executes.
- A ``bash`` command (continuation lines joined, a here-document with its body) runs in bash,
  with these rules per program: ``snakemake`` and ``make`` get ``-n`` (they must plan without
  error, a target file they name must be among the planned outputs, and ``--report`` must
  write its report); ``python -m mujoco.viewer --mjcf FILE`` (a window) becomes
  ``test -f FILE``; the commands of ``SKIP`` are not run, for the reason given there (a
  ``g2p`` one has its ``--help`` checked for the options it uses); ``g2p video`` is skipped
  where no OpenGL context can be made (it fails in CI). Everything else runs as written.
- In python blocks and in commands other than ``snakemake`` and ``make`` (those plan from
  the configs they name), the tiny tree stands in for the study's: ``TINY_NAMES`` puts the
  tiny preset's root, curriculum, configuration and case in place of the default study's.
"""

from __future__ import annotations

import functools
import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

import g2p

ROOT = Path(__file__).resolve().parents[1]
DOCS = ["README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md")),
        "config/README.md"]
#: What a block's copy of the tiny tree takes from the checkout besides the workflow.
EXTRA = ("Makefile", "pyproject.toml", "assets")
TIMEOUT = 300 * float(os.environ.get("G2P_TEST_TIMEOUT_SCALE", "1"))

#: Commands not run (matched on how the command, or a part of an ``&&`` chain, starts), each
#: with its reason. A command matched by none runs: a new snippet is tested by default.
SKIP: dict[str, str] = {
    ". .venv/bin/activate": "the tests already run in the project's environment",
    "g2p bench": "a benchmark (about a minute on an idle host; its figures mean nothing on a "
                 "shared one): its --help is checked for the options it uses",
    "g2p boxes": "babbles every case of the body on three design seeds (about 100 s): its "
                 "--help is checked for the options it uses",
}

#: The default study's names in a path -> the tiny preset's (config/tiny.yaml): its results
#: root, its curriculum, the feedback side of its comparison (render.videos.best), a case its
#: curriculum runs. ``results/`` only where a path starts with it.
TINY_NAMES: dict[str, str] = {
    "results/": yaml.safe_load((ROOT / "config" / "tiny.yaml").read_text())["results_root"]
                .rstrip("/") + "/",
    "/E2H/": "/tiny/",
    "/fb1-tac1-multi/": "/fb1-tac0-multi/",
    "--case heavy": "--case floor",
}
#: snakemake's options that take values (how many; "+": one or more), to tell targets apart.
SNAKEMAKE_VALUES: dict[str, int | str] = {
    "--cores": 1, "-c": 1, "--jobs": 1, "-j": 1, "--report": 1, "--profile": 1,
    "--configfile": "+", "--configfiles": "+", "--config": "+", "-C": "+",
}
VIEWER = re.compile(r"python -m mujoco\.viewer --mjcf\b")
FENCE = re.compile(r"^( {0,3})(`{3,}|~{3,})\s*([^\s`]*)[^`]*$")
HEREDOC = re.compile(r"<<-?\s*(['\"]?)(\w+)\1")
NAMED_FILE = re.compile(r"^#\s*([\w.-]+\.ya?ml)\b")


# --- reading the Markdown ------------------------------------------------------------------------

@dataclass(frozen=True)
class Block:
    doc: str   # path of the document, relative to the repository
    line: int  # line of the opening fence
    lang: str
    text: str


@dataclass(frozen=True)
class Snippet:
    block: Block
    line: int  # the snippet's first line in its document
    text: str  # a python block whole, or one bash command as bash reads it

    @property
    def id(self) -> str:
        return f"{self.block.doc}:{self.line}"


def fenced_blocks(text: str, doc: str) -> list[Block]:
    """The fenced code blocks of a Markdown text, by CommonMark's rule: an opening fence of three
    or more backticks or tildes indented at most three spaces, closed by a fence of the same
    character at least as long (an unclosed block runs to the end of the document)."""
    lines, blocks, i = text.splitlines(), [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence, lang = len(m.group(1)), m.group(2), m.group(3).lower()
        close = re.compile(rf"^ {{0,3}}{re.escape(fence[0])}{{{len(fence)},}}\s*$")
        j, body = i + 1, []
        while j < len(lines) and not close.match(lines[j]):
            line = lines[j]
            body.append(line[min(indent, len(line) - len(line.lstrip(" "))):])
            j += 1
        blocks.append(Block(doc, i + 1, lang, "\n".join(body) + "\n"))
        i = j + 1
    return blocks


def bash_commands(block: Block) -> list[Snippet]:
    """A bash block's commands: a line with its continuation lines, or with its here-document's
    body; blank and comment lines are not commands."""
    lines, out, i = block.text.splitlines(), [], 0
    while i < len(lines):
        start, cmd = i, [lines[i]]
        while cmd[-1].rstrip().endswith("\\") and i + 1 < len(lines):
            i += 1
            cmd.append(lines[i])
        here = HEREDOC.search(" ".join(cmd))
        if here:
            strip_tabs = "<<-" in here.group(0)
            while i + 1 < len(lines):
                i += 1
                cmd.append(lines[i])
                if (lines[i].lstrip("\t") if strip_tabs else lines[i]) == here.group(2):
                    break
        i += 1
        text = "\n".join(cmd)
        if text.strip() and not text.lstrip().startswith("#"):
            out.append(Snippet(block, block.line + 1 + start, text))
    return out


def doc_blocks(doc: str) -> list[Block]:
    return fenced_blocks((ROOT / doc).read_text(encoding="utf-8"), doc)


def named_files(doc: str) -> dict[str, str]:
    """The yaml blocks of a document that name their file in their first line."""
    named = {}
    for b in doc_blocks(doc):
        m = NAMED_FILE.match(b.text) if b.lang in ("yaml", "yml") else None
        if m:
            named[m.group(1)] = b.text
    return named


def snippets() -> list[Snippet]:
    out = []
    for doc in DOCS:
        for b in doc_blocks(doc):
            if b.lang == "python":
                out.append(Snippet(b, b.line + 1, b.text))
            elif b.lang in ("bash", "sh", "shell"):
                out.extend(bash_commands(b))
    return out


SNIPPETS = snippets()


# --- what the test does with a snippet -----------------------------------------------------------

def split_head(text: str) -> tuple[str, str]:
    """A command's command line and its here-document body (empty without one)."""
    lines = text.split("\n")
    for k in range(len(lines)):
        if HEREDOC.search(" ".join(lines[:k + 1])):
            return "\n".join(lines[:k + 1]), "\n".join(lines[k + 1:])
    return text, ""


def segments(head: str) -> list[str]:
    return [s.strip() for s in re.split(r"\s&&\s", head)]


def words(segment: str) -> list[str]:
    return shlex.split(segment.replace("\\\n", " "), comments=True)


def skip_prefix(head: str) -> str | None:
    """The entry of ``SKIP`` a command line (or a part of its chain) starts with, if any."""
    for seg in segments(head):
        flat = " ".join(seg.replace("\\\n", " ").split())
        for prefix in SKIP:
            if flat == prefix or flat.startswith(prefix + " "):
                return prefix
    return None


def tiny_paths(text: str) -> str:
    for study, tiny in TINY_NAMES.items():
        pattern = r"(?<![\w./-])results/" if study == "results/" else re.escape(study)
        text = re.sub(pattern, tiny, text)
    return text


def snakemake_targets(argv: list[str]) -> tuple[list[str], str | None]:
    """(target files, report file) of a snakemake command line."""
    targets, report, i = [], None, 1
    while i < len(argv):
        arg, i = argv[i], i + 1
        n = SNAKEMAKE_VALUES.get(arg.split("=", 1)[0]) if arg.startswith("-") else None
        if n is None:
            if not arg.startswith("-") and "/" in arg:
                targets.append(arg)
            continue
        taken = []
        while "=" not in arg and i < len(argv) and not argv[i].startswith("-") and (
                n == "+" or len(taken) < n):
            taken.append(argv[i])
            i += 1
        if arg.startswith("--report"):
            report = arg.split("=", 1)[1] if "=" in arg else (taken[0] if taken else None)
    return targets, report


def as_run(segment: str) -> str:
    """One part of a command as the test runs it (see the module's docstring)."""
    argv = words(segment)
    if argv and argv[0] in ("snakemake", "make"):
        if "-n" in argv or "--dry-run" in argv:
            return segment
        return re.sub(rf"^{argv[0]}\b", f"{argv[0]} -n", segment, count=1)
    return tiny_paths(VIEWER.sub("test -f", segment))


def env() -> dict[str, str]:
    """The test's own interpreter, its programs (snakemake, g2p) and its g2p, for every child."""
    e = dict(os.environ)
    e["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{e.get('PATH', '')}"
    src = str(Path(g2p.__file__).resolve().parents[1])
    e["PYTHONPATH"] = os.pathsep.join(p for p in (src, e.get("PYTHONPATH")) if p)
    e.setdefault("MPLBACKEND", "Agg")
    return e


def run(argv: list[str], cwd: Path, what: str, stdin: str | None = None) -> str:
    """Run ``argv`` in ``cwd``: its output (stdout, then stderr); unless it exits 0, fail with
    the output's tail."""
    try:
        proc = subprocess.run(argv, cwd=cwd, env=env(), input=stdin, capture_output=True,
                              text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{what}: timed out after {TIMEOUT:.0f} s")
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-40:])
        pytest.fail(f"{what}: exit {proc.returncode} in {cwd}\n{tail}")
    return proc.stdout + proc.stderr


#: A python block as an interactive session runs it: each top-level expression's value shown.
SESSION = """
import ast, sys
ns = {"__name__": "__main__"}
for node in ast.parse(sys.stdin.read(), "<snippet>").body:
    if isinstance(node, ast.Expr):
        print(repr(eval(compile(ast.Expression(node.value), "<snippet>", "eval"), ns)))
    else:
        exec(compile(ast.Module([node], []), "<snippet>", "exec"), ns)
"""


@functools.cache
def gl_missing() -> str | None:
    """Why no OpenGL context can be made (None: it can)."""
    from g2p.video import render

    try:
        render.check_gl()
    except render.RenderUnavailable as e:
        return str(e)
    return None


def check_help(segment: str, cwd: Path) -> None:
    """A g2p command not run: its --help works and lists every option the command uses."""
    argv = words(tiny_paths(segment))
    text = run([*argv[:2], "--help"], cwd, f"{' '.join(argv[:2])} --help")
    for opt in (a.split("=", 1)[0] for a in argv[2:] if a.startswith("--")):
        assert opt in text, f"{' '.join(argv[:2])} has no option {opt} (its --help)"


class Runner:
    """The snippets of each block in their block's copy of the tiny tree, in order, each once."""

    def __init__(self, tiny: Path, tmp: Path):
        self.tiny, self.tmp = tiny, tmp
        self.workdirs: dict[Block, Path] = {}
        self.outcomes: dict[Snippet, str | None] = {}  # skip reason, or None: it ran
        self.failed: set[Snippet] = set()

    def workdir(self, block: Block) -> Path:
        if block not in self.workdirs:
            work = self.tmp / f"{block.doc.replace('/', '_')}-{block.line}"
            shutil.copytree(self.tiny, work, symlinks=True)
            for name in EXTRA:
                src = ROOT / name
                (shutil.copytree if src.is_dir() else shutil.copy2)(src, work / name)
            for name, text in named_files(block.doc).items():
                (work / name).write_text(text, encoding="utf-8")
            self.workdirs[block] = work
        return self.workdirs[block]

    def outcome(self, snippet: Snippet) -> str | None:
        """Run the snippet (after the block's earlier ones); its skip reason, or None."""
        block = [s for s in SNIPPETS if s.block == snippet.block and s.line <= snippet.line]
        for s in block:
            if s in self.failed:
                pytest.fail(f"{s.id}, earlier in this block, fails (its own test says how)")
            if s not in self.outcomes:
                self.failed.add(s)  # until it has run
                self.outcomes[s] = self._run(s)
                self.failed.discard(s)
        return self.outcomes[snippet]

    def _run(self, snippet: Snippet) -> str | None:
        work = self.workdir(snippet.block)
        if snippet.block.lang == "python":
            run([sys.executable, "-c", SESSION], work, snippet.id, stdin=tiny_paths(snippet.text))
            return None
        head, body = split_head(snippet.text)
        prefix, parts = skip_prefix(head), segments(head)
        cli = [seg for seg in parts if words(seg)[:1] == ["g2p"]]
        if prefix:
            for seg in cli:
                check_help(seg, work)
            return SKIP[prefix]
        if any(words(seg)[:2] == ["g2p", "video"] for seg in parts) and gl_missing():
            for seg in cli:
                check_help(seg, work)
            if os.environ.get("CI"):
                pytest.fail(f"CI must render: {gl_missing()}")
            return f"renders, and no OpenGL context can be made here: {gl_missing()}"
        script = " && ".join(as_run(seg) for seg in parts) + ("\n" + body if body else "")
        out = run(["bash", "-c", f"set -eo pipefail\n{script}"], work, snippet.id)
        for seg in parts:
            argv = words(seg)
            if argv[:1] != ["snakemake"]:
                continue
            targets, report = snakemake_targets(argv)
            planned = {o for line in out.splitlines() if line.strip().startswith("output: ")
                       for o in line.strip().removeprefix("output: ").split(", ")}
            for target in targets:
                assert target in planned, f"{snippet.id}: the dry run plans no job for {target}"
            if report:
                assert (work / report).is_file(), f"{snippet.id}: wrote no report {report}"
        return None


# --- the tests -----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def runner(tiny_ref, tmp_path_factory) -> Runner:
    return Runner(tiny_ref, tmp_path_factory.mktemp("snippets"))


@pytest.mark.pipeline
@pytest.mark.parametrize("snippet", SNIPPETS, ids=[s.id for s in SNIPPETS])
def test_snippet_runs(snippet: Snippet, runner: Runner):
    reason = runner.outcome(snippet)
    if reason:
        pytest.skip(f"{snippet.id}: {reason}")


def test_every_skip_names_a_documented_command():
    """The allow-list stays small and current: each entry skips some snippet."""
    used = {skip_prefix(split_head(s.text)[0]) for s in SNIPPETS if s.block.lang != "python"}
    assert set(SKIP) <= used, f"unused entries: {sorted(set(SKIP) - used)}"


def test_the_docs_have_python_and_bash_snippets():
    langs = {(s.block.doc, s.block.lang) for s in SNIPPETS}
    assert {("README.md", "python"), ("README.md", "bash")} <= langs


def test_fences_and_commands_are_read_as_markdown_and_bash_read_them():
    text = "\n".join([
        "````markdown", "```bash", "not a block", "```", "````",
        "  ~~~ bash", "  snakemake --cores 2 \\", "      audit   # the audit", "",
        "  # a comment", "  cat > my.yaml <<'EOF'", "  a: 1", "  EOF", "  g2p x && g2p y", "  ~~~",
        "```python", "x = 1", "```",
    ])
    blocks = fenced_blocks(text, "doc.md")
    assert [(b.lang, b.line) for b in blocks] == [("markdown", 1), ("bash", 6), ("python", 16)]
    assert blocks[0].text == "```bash\nnot a block\n```\n"
    cmds = bash_commands(blocks[1])
    assert [(c.line, c.text) for c in cmds] == [
        (7, "snakemake --cores 2 \\\n    audit   # the audit"),
        (11, "cat > my.yaml <<'EOF'\na: 1\nEOF"),
        (14, "g2p x && g2p y")]
    assert split_head(cmds[1].text) == ("cat > my.yaml <<'EOF'", "a: 1\nEOF")
    assert segments(cmds[2].text) == ["g2p x", "g2p y"]
    assert as_run("snakemake --cores 2 audit") == "snakemake -n --cores 2 audit"
    assert as_run("g2p video results/runs/E2H/cyclical/fb1-tac1-multi/seed0/x.parquet "
                  "--case heavy") == ("g2p video results/tiny/runs/tiny/cyclical/fb1-tac0-multi/"
                                      "seed0/x.parquet --case floor")
    assert as_run("g2p compare old/results/ results/") == "g2p compare old/results/ results/tiny/"
    assert as_run("python -m mujoco.viewer --mjcf a.xml") == "test -f a.xml"
    assert snakemake_targets(words(
        "snakemake --cores 2 results/a.parquet --configfile c/a.yaml b.yaml --report r/x.zip"
    )) == (["results/a.parquet"], "r/x.zip")
