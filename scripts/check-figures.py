#!/usr/bin/python3
"""Checks that the figures the README and docs/ quote are what their commands print now
(tests `figures_fast`, default run, and `figures_slow`, label slow; docs/figures.md).

docs/figures.toml lists every quoted figure: the doc file, the exact text quoted there, the command
that produces it and where each number of the text is in that command's outputs. This script runs
each needed command once, into a temporary folder, reads the values, rounds each to the precision
the text quotes it to (as many decimals, or for 3.4e-4 as many mantissa decimals) and checks that
(a) the doc holds the text (every figure of the list, whatever --speed says) and (b) the text
equals the text rebuilt from the fresh values.
Figures marked `check = false` (timings: they differ from run to run) are only looked for in
their doc; a `tolerance` checks a figure within that relative band instead of to its digits.

Usage: scripts/check-figures.py --doggy PROGRAM [--speed fast|slow|all] [--command NAME]...
                                [--keep DIR [--reuse]] [--verbose] [SOURCE_DIR]
Exit 0 when every figure holds, 1 with one line per mismatch (doc, quoted text, command, the
text rebuilt from the fresh values), 2 for a bad list or option.
"""
import argparse
import csv
import json
import math
import os
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib

MINUS = "\u2212"
# One number of a quoted text: an optional sign (not after a digit: 16-55 is a range), digits with
# optional thousands groups ("1 070", "1,000", "10 938"), decimals, an exponent. Not part of a
# word (p50, τ_lim) or of a longer number.
NUMBER = re.compile(r"(?<![\w.])(?P<sign>[+\u2212-](?=\d))?"
                    r"(?P<int>\d{1,3}(?:(?P<sep>[ \u2009\u202f,])\d{3}(?![\d]))(?:(?P=sep)\d{3}(?!\d))*|\d+)"
                    r"(?P<frac>\.\d+)?(?:[eE](?P<exp>[+\u2212-]?\d+))?(?!\w|\.\d)")


class ListError(Exception):
    pass


def squash(text):
    return re.sub(r"\s+", " ", text).strip()


def numbers_in(text):
    return list(NUMBER.finditer(text))


def canonical(match):
    """A quoted number as (digits, decimals, exponent) strings, sign and thousands dropped."""
    sign = "-" if match.group("sign") in ("-", MINUS) else ""
    integer = re.sub(r"[ \u2009\u202f,]", "", match.group("int"))
    frac = match.group("frac") or ""
    exp = match.group("exp")
    return sign, integer + frac, len(frac) - 1 if frac else 0, None if exp is None else int(exp.replace(MINUS, "-"))


def render(value, like):
    """value with the precision of the quoted number `like`, written in its style."""
    sign, _, decimals, exp = canonical(like)
    if exp is not None:
        mantissa, _, e = f"{value:.{decimals}e}".partition("e")
        text = f"{mantissa}e{int(e)}"
    else:
        text = f"{value:.{decimals}f}"
    if re.fullmatch(r"-0(\.0*)?", text) or re.fullmatch(r"-0(\.0*)?e.*", text):
        text = text[1:]  # -0.00 is 0.00
    negative = text.startswith("-")
    text = text.lstrip("-")
    quoted = like.group(0)
    separator = like.group("sep")
    if separator and exp is None:
        integer, _, frac = text.partition(".")
        groups = []
        while len(integer) > 3:
            groups.insert(0, integer[-3:])
            integer = integer[:-3]
        groups.insert(0, integer)
        text = separator.join(groups) + ("." + frac if frac else "")
    if exp is not None and "E" in quoted:
        text = text.replace("e", "E")
    if negative:
        text = (MINUS if MINUS in quoted or MINUS in (like.string[:like.start()] + like.string[like.end():]) else "-") + text
    elif like.group("sign") == "+":
        text = "+" + text
    return text


def same(value, like):
    """Does value, rounded as `like` is quoted, give `like`? (−0.000 and 0.000 are the same.)"""
    def plain(text):
        text = text.replace(MINUS, "-").lstrip("+")
        return text.lstrip("-") if re.fullmatch(r"-?[0.]*(e.*)?", text.replace(" ", "").replace(",", "")) else text
    if plain(render(value, like)) == plain(like.group(0)):
        return True
    # A tie: 737.305 (a printed figure, itself rounded) gives 737.30 or 737.31 depending on the
    # digits it lost; either is the quoted precision's rounding.
    _, digits, decimals, exp = canonical(like)
    unit = 10.0 ** (-decimals + (exp or 0))
    quoted = number_of(like.group(0))
    return abs(value - quoted) <= 0.5 * unit * (1 + 1e-9)


def number_of(text):
    match = NUMBER.fullmatch(text.strip())
    if not match:
        return None
    sign, digits, _, exp = canonical(match)
    return float(sign + digits + ("" if exp is None else f"e{exp}"))


# --- the outputs -----------------------------------------------------------------------------------

def load(folder, name, cache):
    if name not in cache:
        path = os.path.join(folder, name)
        if not os.path.isfile(path):
            raise ListError(f"the command wrote no {name}")
        with open(path, encoding="utf-8") as f:
            if name.endswith(".json"):
                cache[name] = json.load(f)
            elif name.endswith(".csv"):
                rows = list(csv.DictReader(f))
                for row in rows:
                    for key, text in row.items():
                        try:
                            row[key] = float(text)
                        except (TypeError, ValueError):
                            pass
                cache[name] = rows
            else:
                cache[name] = f.read()
    return cache[name]


TOKEN = re.compile(r"\.?([A-Za-z_][\w-]*)|\[\"([^\"]*)\"\]|\[(\?)?([^\]]*)\]")


def matches(item, condition):
    for clause in condition.split(","):
        if "~" in clause and ("=" not in clause or clause.index("~") < clause.index("=")):
            key, _, part = clause.partition("~")  # k~text: k's value contains text
            if not isinstance(item, dict) or part not in str(item.get(key, "")):
                return False
            continue
        key, _, wanted = clause.partition("=")
        if not isinstance(item, dict) or key not in item:
            return False
        have = item[key]
        if isinstance(have, (int, float)) and not isinstance(have, bool) and number_of(wanted) is not None:
            if have != number_of(wanted):
                return False
        elif str(have) != wanted:
            return False
    return True


def walk(data, path):
    """A small path language: key, .key, ["key"], [N], [k=v] (the first item with k = v; k~v:
    whose k contains v), [?k=v,k2=v2] (every such item), [*] (every item, or a dict's values); a key applied to a list
    maps over it."""
    position = 0
    while position < len(path):
        token = TOKEN.match(path, position)
        if not token:
            raise ListError(f"cannot read the path {path!r} at {path[position:]!r}")
        position = token.end()
        key = token.group(1) if token.group(1) is not None else token.group(2)
        if key is not None:
            if isinstance(data, list):
                data = [item[key] for item in data]
            elif isinstance(data, dict) and key in data:
                data = data[key]
            else:
                raise ListError(f"no key {key!r} in the outputs (path {path!r})")
            continue
        inside = token.group(4)
        if inside == "*":
            if isinstance(data, dict):
                data = list(data.values())
            continue
        if re.fullmatch(r"-?\d+", inside):
            data = data[int(inside)]
        elif token.group(3):
            data = [item for item in data if matches(item, inside)]
        else:
            found = [item for item in data if matches(item, inside)]
            if not found:
                raise ListError(f"no item with {inside} in the outputs (path {path!r})")
            data = found[0]
    return data


def flatten(data):
    if isinstance(data, list):
        return [x for item in data for x in flatten(item)]
    if isinstance(data, bool):
        return [float(data)]
    if isinstance(data, (int, float)):
        return [float(data)]
    if data is None:
        return [math.nan]
    raise ListError(f"not a number: {str(data)[:60]!r}")


FUNCTIONS = {
    "norm": lambda xs: [math.sqrt(sum(x * x for x in xs))],
    "max": lambda xs: [max(xs)],
    "min": lambda xs: [min(xs)],
    "sum": lambda xs: [sum(xs)],
    "mean": lambda xs: [statistics.fmean(xs)],
    "median": lambda xs: [statistics.median(xs)],
    "len": lambda xs: [float(len(xs))],
    "abs": lambda xs: [abs(x) for x in xs],
    "neg": lambda xs: [-x for x in xs],
}


def value(folder, spec, cache):
    """The numbers one entry of `values` names: FILE:PATH (JSON or CSV), FILE~REGEX (every group
    of the first match), or several of these joined by " + ", " - ", " * ", " / " (element by element,
    left to right), then
    |norm, |max, |abs, |*1e3, |-100, |atmost 200 (for a quoted "200+": the cap), … in order."""
    source, pipes = spec.strip(), []
    while True:  # the trailing |functions (a regular expression may hold | itself)
        pipe = re.search(r"\|\s*(" + "|".join(FUNCTIONS) + r"|[-+*/][0-9.eE+-]+|atmost [0-9.eE+-]+)\s*$", source)
        if not pipe:
            break
        pipes.insert(0, pipe.group(1))
        source = source[:pipe.start()].strip()
    terms = [source] if "~" in source else re.split(r" ([-+*/]) ", source)
    if pipes and pipes[0] == "len" and len(terms) == 1:  # the length of a list of anything
        numbers, pipes = [float(len(source_data(folder, source, cache)))], pipes[1:]
    else:
        numbers = source_numbers(folder, terms[0], cache)
    for sign, term in zip(terms[1::2], terms[2::2]):
        other = source_numbers(folder, term, cache)
        if len(other) != len(numbers):
            raise ListError(f"{spec!r}: {len(numbers)} and {len(other)} numbers do not add up")
        operation = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b, "/": lambda a, b: a / b}[sign]
        numbers = [operation(a, b) for a, b in zip(numbers, other)]
    for pipe in pipes:
        if pipe in FUNCTIONS:
            numbers = FUNCTIONS[pipe](numbers)
        elif pipe.startswith("atmost ") and number_of(pipe[7:]) is not None:
            numbers = [min(x, number_of(pipe[7:])) for x in numbers]  # "200+": the cap reached
        elif pipe[:1] in "*/+-" and number_of(pipe[1:]) is not None:
            k = number_of(pipe[1:])
            apply = {"*": lambda x: x * k, "/": lambda x: x / k, "+": lambda x: x + k, "-": lambda x: x - k}[pipe[0]]
            numbers = [apply(x) for x in numbers]
        else:
            raise ListError(f"unknown function |{pipe} in {spec!r}")
    return numbers


def source_data(folder, source, cache):
    if "~" in source and (":" not in source or source.index("~") < source.index(":")):
        name, _, pattern = source.partition("~")
        try:
            found = re.search(pattern, load(folder, name, cache), re.S)
        except re.error as error:
            raise ListError(f"bad regular expression {pattern!r}: {error}")
        if not found:
            raise ListError(f"{name} has no match of {pattern!r}")
        data = [float(g.replace(MINUS, "-")) for g in found.groups()] if found.groups() else [1.0]
        return data
    name, _, path = source.partition(":")
    return walk(load(folder, name, cache), path)


def source_numbers(folder, source, cache):
    return flatten(source_data(folder, source, cache))


# --- the list ---------------------------------------------------------------------------------------

def read_list(root):
    path = os.path.join(root, "docs", "figures.toml")
    with open(path, "rb") as f:
        data = tomllib.load(f)
    commands = data.get("command", {})
    figures = data.get("figure", [])
    for name, command in commands.items():
        if "run" not in command or command.get("speed") not in ("fast", "slow"):
            raise ListError(f"docs/figures.toml: command {name} needs run and speed (fast or slow)")
    for number, figure in enumerate(figures, start=1):
        figure["index"] = number
        for key in ("doc", "text", "command"):
            if key not in figure:
                raise ListError(f"docs/figures.toml: figure {number} ({figure.get('text', '?')!r}) has no {key}")
        if figure["command"] not in commands:
            raise ListError(f"docs/figures.toml: figure {figure['text']!r} names the command {figure['command']!r},"
                            " which the list does not define")
        checked = figure.get("check", True)
        if not checked and "reason" not in figure:
            raise ListError(f"docs/figures.toml: figure {figure['text']!r} is not checked and gives no reason")
        if checked and "values" not in figure:
            raise ListError(f"docs/figures.toml: figure {figure['text']!r} has no values")
    return commands, figures


def run(command, doggy, build, out, verbose):
    bin_folder = os.path.join(out, ".bin")
    os.makedirs(bin_folder, exist_ok=True)
    os.symlink(os.path.abspath(doggy), os.path.join(bin_folder, "doggy"))
    line = command["run"].replace("{out}", shlex.quote(out)).replace("{build}", shlex.quote(build))
    env = dict(os.environ, PATH=bin_folder + os.pathsep + os.environ.get("PATH", ""))
    started = time.monotonic()
    with open(os.path.join(out, "stdout.txt"), "w") as stdout, open(os.path.join(out, "stderr.txt"), "w") as stderr:
        status = subprocess.run(["bash", "-c", line], cwd=ROOT, env=env, stdout=stdout, stderr=stderr,
                                stdin=subprocess.DEVNULL, timeout=command.get("timeout", 3600)).returncode
    if verbose:
        print(f"ran {command['run']} in {time.monotonic() - started:.1f} s (exit {status})", file=sys.stderr)
    return status


def main():
    global ROOT
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--doggy", default=None, help="the doggy program (default: build/release/bin/doggy)")
    parser.add_argument("--build", default=None, help="the build folder for {build} (default: the program's ../)")
    parser.add_argument("--speed", choices=("fast", "slow", "all"), default="fast")
    parser.add_argument("--command", action="append", default=[], help="only the figures of this command")
    parser.add_argument("--keep", default=None, help="write the outputs into this folder and keep them")
    parser.add_argument("--reuse", action="store_true",
                        help="with --keep: take a command's outputs from an earlier run into the same folder")
    parser.add_argument("--verbose", action="store_true", help="every figure, its fresh value and the run times")
    parser.add_argument("root", nargs="?", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    args = parser.parse_args()
    ROOT = os.path.abspath(args.root)
    doggy = os.path.abspath(args.doggy or os.path.join(ROOT, "build/release/bin/doggy"))
    build = os.path.abspath(args.build or os.path.join(os.path.dirname(doggy), ".."))
    try:
        commands, figures = read_list(ROOT)
    except (ListError, tomllib.TOMLDecodeError, OSError) as error:
        print(f"check-figures: {error}")
        return 2
    for name in args.command:
        if name not in commands:
            print(f"check-figures: no command {name} in docs/figures.toml")
            return 2

    def selected(figure):
        command = commands[figure["command"]]
        return ((args.speed == "all" or command["speed"] == args.speed)
                and (not args.command or figure["command"] in args.command))

    chosen = [f for f in figures if selected(f)]
    problems = []
    docs = {}
    # Whether the docs still quote the texts costs nothing: every figure of the list, whatever its
    # speed (unless --command picks some).
    for figure in (chosen if args.command else figures):
        doc = figure["doc"]
        if doc not in docs:
            try:
                with open(os.path.join(ROOT, doc), encoding="utf-8") as f:
                    docs[doc] = squash(f.read())
            except OSError:
                docs[doc] = None
        if docs[doc] is None:
            problems.append(f"{doc}: no such file (figure {figure['text']!r})")
        elif squash(figure["text"]) not in docs[doc]:
            problems.append(f"{doc}: does not quote {figure['text']!r} (docs/figures.toml figure {figure['index']})")

    needed = []
    for figure in chosen:
        if figure.get("check", True) and figure["command"] not in needed:
            needed.append(figure["command"])
    scratch = args.keep or tempfile.mkdtemp(prefix="doggy-figures-")
    outputs = {}
    started = time.monotonic()
    for name in needed:
        out = os.path.join(scratch, name)
        if args.reuse and os.path.isdir(out):
            outputs[name] = (out, None)  # the outputs of an earlier --keep run
            continue
        if os.path.exists(out):
            subprocess.run(["rm", "-rf", out], check=True)
        os.makedirs(out)
        try:
            status = run(commands[name], doggy, build, out, args.verbose)
        except subprocess.TimeoutExpired:
            status = "timeout"
        allowed = commands[name].get("exit", [0])
        outputs[name] = (out, None if status in allowed else f"exit status {status} (expected {allowed})")

    checked = 0
    for figure in chosen:
        if not figure.get("check", True):
            continue
        command = commands[figure["command"]]
        where = f"({command['run']})"
        out, failure = outputs[figure["command"]]
        text = figure["text"]
        if failure:
            problems.append(f"{figure['doc']}: {text!r}: the command failed: {failure} {where}")
            continue
        quoted = numbers_in(text)
        cache = {}
        fresh = []
        try:
            for spec in figure["values"]:
                fresh += [None] if spec == "-" else value(out, spec, cache)
        except (ListError, KeyError, IndexError, TypeError, ValueError, statistics.StatisticsError) as error:
            problems.append(f"{figure['doc']}: {text!r}: {error} {where}")
            continue
        scale = figure.get("scale", 1.0)
        fresh = [None if v is None else v * scale for v in fresh]
        if len(fresh) != len(quoted):
            problems.append(f"{figure['doc']}: {text!r} quotes {len(quoted)} numbers, docs/figures.toml gives "
                            f"{len(fresh)} values {where}")
            continue
        checked += 1
        tolerance = figure.get("tolerance")
        rebuilt, last, good = [], 0, True
        for like, v in zip(quoted, fresh):
            rebuilt.append(text[last:like.start()])
            last = like.end()
            if v is None:
                rebuilt.append(like.group(0))
                continue
            if tolerance is not None:
                have = number_of(like.group(0))
                ok = math.isfinite(v) and abs(v - have) <= tolerance * abs(have)
            else:
                ok = math.isfinite(v) and same(v, like)
            good &= ok
            rebuilt.append(render(v, like) if math.isfinite(v) else str(v))
        rebuilt.append(text[last:])
        new = "".join(rebuilt)
        band = f" (within {tolerance:.0%})" if tolerance is not None else ""
        if not good:
            problems.append(f"{figure['doc']}: {text!r} is now {new!r}{band} {where}")
        elif args.verbose:
            print(f"ok {figure['doc']}: {text!r}{band}", file=sys.stderr)

    for problem in problems:
        print(problem)
    skipped = sum(1 for f in chosen if not f.get("check", True))
    print(f"check-figures: {len(chosen)} figures ({args.speed}): {checked} checked, {skipped} not checked "
          f"(timings), {len(needed)} commands in {time.monotonic() - started:.0f} s; {len(problems)} problems"
          + (f"; outputs in {scratch}" if args.keep else ""), file=sys.stderr)
    if not args.keep:
        subprocess.run(["rm", "-rf", scratch])
    return 1 if problems else 0


ROOT = ""

if __name__ == "__main__":
    sys.exit(main())
