#!/usr/bin/env python3
"""Lists the functions longer than a limit (default 60 lines) in the library and the CLI.

A function is a brace block opened at namespace scope that is not a namespace, class, struct,
enum or union (so member functions defined inside a class body are not counted); its length
runs from the line of its opening brace to the line of its closing one. Comments, string and
character literals are blanked before the braces are counted.

  scripts/long_functions.py [--max-lines 60] [FILE ...]   (default: libcalibformer/ and apps/)
Exit status 1 when some function is longer.
"""
import argparse
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def code_of(line):
    line = re.sub(r'//.*', '', line)
    line = re.sub(r'"([^"\\]|\\.)*"', '""', line)
    return re.sub(r"'(\\.|[^'\\])'", "''", line)


def long_functions(path, max_lines):
    lines = path.read_text().split('\n')
    depth, start, start_depth, namespaces = 0, None, 0, set()
    for i, line in enumerate(lines):
        code = code_of(line)
        for j, ch in enumerate(code):
            if ch == '{':
                before = code[:j].strip()
                opens_namespace = re.match(r'^(namespace|extern)', before) or (
                    before == '' and i > 0 and re.match(r'^\s*namespace', lines[i - 1]))
                if opens_namespace:
                    namespaces.add(depth)
                elif (start is None and all(d in namespaces for d in range(depth))
                      and not re.match(r'^(struct|class|enum|union)\b', before)):
                    start, start_depth = i, depth
                depth += 1
            elif ch == '}':
                depth -= 1
                namespaces.discard(depth)
                if start is not None and depth == start_depth:
                    if i - start + 1 > max_lines:
                        yield start + 1, i - start + 1, lines[start].strip()[:70]
                    start = None


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('files', nargs='*')
    p.add_argument('--max-lines', type=int, default=60)
    a = p.parse_args()
    files = [pathlib.Path(f) for f in a.files] or sorted(
        f for d in ('libcalibformer', 'apps') for f in (ROOT / d).rglob('*')
        if f.suffix in ('.cpp', '.h'))
    found = 0
    for f in files:
        for line, length, text in long_functions(f, a.max_lines):
            print(f'{f}:{line}: {length} lines: {text}')
            found += 1
    print(f'{found} functions over {a.max_lines} lines', file=sys.stderr)
    return 1 if found else 0


if __name__ == '__main__':
    sys.exit(main())
