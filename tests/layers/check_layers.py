#!/usr/bin/env python3
"""The source folders' layering, from their #include lines: each folder includes only its own
headers and those of the folders below it (app -> mission -> web, render, sim -> engine).
An include that reaches up, or a header that no folder has, fails with the file and line."""
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..')
# What each folder may include besides itself.
ALLOWED = {
    'engine': set(),
    'sim': {'engine'},
    'render': {'engine'},
    'web': {'engine'},
    'mission': {'engine', 'sim', 'render', 'web'},
    'app': {'engine', 'sim', 'render', 'web', 'mission'},
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def owner(header, including_dir, including_file):
    """The folder whose include path provides `header` (the including file's own folder first)."""
    if os.path.exists(os.path.join(os.path.dirname(including_file), header)):
        return including_dir
    found = [d for d in ALLOWED if os.path.exists(os.path.join(ROOT, d, header))]
    if including_dir in found:
        return including_dir
    return found[0] if len(found) == 1 else (found or None)


def main():
    problems = []
    for top in ALLOWED:
        for dirpath, dirnames, files in os.walk(os.path.join(ROOT, top)):
            dirnames[:] = [d for d in dirnames if d != 'node_modules']
            for name in files:
                if not name.endswith(('.h', '.cpp')):
                    continue
                path = os.path.join(dirpath, name)
                with open(path, encoding='utf-8') as f:
                    for number, line in enumerate(f, 1):
                        m = INCLUDE.match(line)
                        if not m:
                            continue
                        where = f'{os.path.relpath(path, ROOT)}:{number}'
                        o = owner(m.group(1), top, path)
                        if o is None:
                            problems.append(f'{where}: "{m.group(1)}" is in no source folder')
                        elif isinstance(o, list):
                            problems.append(f'{where}: "{m.group(1)}" is in several folders: {", ".join(o)}')
                        elif o != top and o not in ALLOWED[top]:
                            problems.append(f'{where}: {top}/ includes "{m.group(1)}" of {o}/, above it')
    for p in problems:
        print(p)
    if problems:
        print(f'layers: {len(problems)} include(s) break the layering', file=sys.stderr)
        return 1
    print('layers: every include stays in its folder or goes down (app -> mission -> web, render, sim -> engine)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
