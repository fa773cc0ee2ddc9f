#!/usr/bin/python3
"""Checks that the documentation matches the tree (a default test, `docs_match_tree`):

1. The README's layout table and docs/architecture.md name every folder of the layout: the top
   level, and the folders of firmware/, robot/, solvers/ and experiments/ that hold code; and
   every `folder/` path they name exists.
2. Every relative link of README.md and docs/*.md points at a file or folder that exists.
3. Every Markdown file a source, build, script or parameter file cites exists in the repository
   (from the top folder, e.g. docs/model.md, or beside the citing file): no citation of notes a
   reader of the repository does not have. The commands' own outputs (report.md, summary.md) are
   not citations.
4. README.md and docs/*.md do not cite the project's issue tracker ("issue 15"): a reader of the
   repository has the docs, not the tracker; they say what they mean instead.
5. With --doggy PROGRAM: the "Every option" section of docs/command-line.md is what the program's
   `--help` prints now (scripts/docs-figures.sh --help-text regenerates it).

Usage: scripts/check-docs.py [--doggy PROGRAM] [SOURCE_DIR]
Exit 0 when all hold, 1 with one line per problem.
"""
import os
import re
import subprocess
import sys

ARGS = sys.argv[1:]
DOGGY = None
if len(ARGS) >= 2 and ARGS[0] == "--doggy":
    DOGGY, ARGS = ARGS[1], ARGS[2:]
ROOT = os.path.abspath(ARGS[0] if ARGS else os.path.join(os.path.dirname(__file__), ".."))
SKIP = {".git", "build", "doggy-out", "__pycache__"}
CODE_ENDINGS = (".cpp", ".hpp", ".h", ".c", ".S", ".cmake", ".sh", ".py", ".yaml", ".ld", ".txt", ".json")


def read(relative):
    with open(os.path.join(ROOT, relative), encoding="utf-8") as f:
        return f.read()


def layout_folders():
    """The folders the layout documents: top level, and one level down in the code layers."""
    folders = [d for d in sorted(os.listdir(ROOT)) if os.path.isdir(os.path.join(ROOT, d)) and d not in SKIP
               and not d.startswith(".")]
    for layer in ("firmware", "robot", "solvers", "experiments", "tests"):
        for d in sorted(os.listdir(os.path.join(ROOT, layer))):
            if os.path.isdir(os.path.join(ROOT, layer, d)) and d not in ("include", "src"):
                folders.append(f"{layer}/{d}")
    return [f + "/" for f in folders]


def mentions(text, folder):
    """`folder/` written out, or, inside its layer's table row, as the short `name/`."""
    if f"`{folder}" in text or f"{folder}" in text:
        return True
    layer, _, name = folder.rstrip("/").partition("/")
    if not name:
        return False
    row = re.search(r"^\|\s*`" + re.escape(layer) + r"/`.*$", text, re.M)
    return bool(row and f"`{name}/" in row.group(0))


def check_layout(problems):
    readme = read("README.md")
    table = readme[readme.find("## Layout"):]
    table = table[:table.find("\n## ", 4)] if "\n## " in table[4:] else table
    architecture = read("docs/architecture.md")
    for folder in layout_folders():
        if not mentions(table, folder):
            problems.append(f"README.md: the layout table does not name {folder}")
        if not mentions(architecture, folder):
            problems.append(f"docs/architecture.md: does not name {folder}")
    for name, text in (("README.md", table), ("docs/architecture.md", architecture)):
        for path in set(re.findall(r"`((?:firmware|robot|problems|solvers|experiments|tests)/[\w./-]*?/)`", text)):
            if not os.path.isdir(os.path.join(ROOT, path)):
                problems.append(f"{name}: names {path}, which does not exist")


def check_links(problems):
    pages = ["README.md"] + [os.path.join("docs", f) for f in sorted(os.listdir(os.path.join(ROOT, "docs")))
                             if f.endswith(".md")]
    for page in pages:
        base = os.path.dirname(page)
        for target in re.findall(r"\]\(([^)\s]+)\)", read(page)):
            if re.match(r"^[a-z]+:", target) or target.startswith("#"):
                continue
            path = target.split("#")[0]
            if path and not os.path.exists(os.path.join(ROOT, base, path)):
                problems.append(f"{page}: the link {target} points at nothing")


def check_no_tracker(problems):
    pages = ["README.md"] + [os.path.join("docs", f) for f in sorted(os.listdir(os.path.join(ROOT, "docs")))
                             if f.endswith(".md")]
    for page in pages:
        for number, line in enumerate(read(page).splitlines(), start=1):
            if re.search(r"\bissues? #?\d+", line, re.IGNORECASE):
                problems.append(f"{page}:{number}: cites the issue tracker: {line.strip()[:80]}")


# Markdown files the commands write into their --out folders: named in code, not cited.
OUTPUT_PAGES = {"report.md", "summary.md"}


def check_citations(problems):
    cited = re.compile(r"(?<![\w./-])((?:[\w.-]+/)*[\w-]+\.md)\b")
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP and not d.startswith(".")]
        for name in files:
            if not (name.endswith(CODE_ENDINGS) or name == "CMakeLists.txt"):
                continue
            relative = os.path.relpath(os.path.join(folder, name), ROOT)
            for number, line in enumerate(read(relative).splitlines(), start=1):
                for page in cited.findall(line):
                    if page in OUTPUT_PAGES:
                        continue
                    if not (os.path.isfile(os.path.join(ROOT, page)) or os.path.isfile(os.path.join(folder, page))):
                        problems.append(f"{relative}:{number}: cites {page}, which is not in the repository")


def check_help_text(problems):
    page = read("docs/command-line.md")
    begin, end = "<!-- help-text:begin -->\n", "<!-- help-text:end -->"
    if begin not in page or end not in page:
        problems.append("docs/command-line.md: no help-text markers")
        return
    documented = page[page.index(begin) + len(begin):page.index(end)].strip()
    printed = subprocess.run(["bash", os.path.join(ROOT, "scripts/docs-figures.sh"), "--help-text"],
                             env=dict(os.environ, DOGGY=DOGGY), capture_output=True, text=True, cwd=ROOT)
    if printed.returncode != 0:
        problems.append(f"scripts/docs-figures.sh --help-text failed: {printed.stderr.strip()[:200]}")
    elif printed.stdout.strip() != documented:
        a, b = documented.splitlines(), printed.stdout.strip().splitlines()
        first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
        problems.append(f"docs/command-line.md: the help text differs from {DOGGY} --help from its line {first + 1} "
                        f"on (regenerate: DOGGY={DOGGY} bash scripts/docs-figures.sh --help-text)")


def main():
    problems = []
    check_layout(problems)
    check_links(problems)
    check_citations(problems)
    check_no_tracker(problems)
    if DOGGY:
        check_help_text(problems)
    for p in problems:
        print(p)
    print(f"check-docs: {len(problems)} problems", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
