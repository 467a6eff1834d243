#!/usr/bin/env python3
"""Import graph between the files of a Rust crate's src/: parses every `use` item (crate::, super::, self:: and
child-module paths, grouped and multi-line, `pub use` re-exports followed through lib.rs / mod.rs), builds
file -> file edges and reports every cycle (strongly connected component with more than one file).
Usage: cloth-cycles.py CRATE_SRC_DIR"""
import os, re, sys
from itertools import count

root = sys.argv[1]
files = {}  # module path tuple -> file
for dp, _, fs in os.walk(root):
    for f in fs:
        if not f.endswith('.rs'):
            continue
        rel = os.path.relpath(os.path.join(dp, f), root)
        parts = rel[:-3].split(os.sep)
        if parts == ['lib'] or parts == ['main']:
            mod = ()
        elif parts[-1] == 'mod':
            mod = tuple(parts[:-1])
        else:
            mod = tuple(parts)
        files[mod] = rel

def strip_comments(text):
    text = re.sub(r'/\*.*?\*/', '', text, flags=re.S)
    return '\n'.join(l.split('//')[0] if not l.lstrip().startswith('//') else '' for l in text.split('\n'))

def use_items(text):
    """(is_test, is_pub, tree) for each `use` item; inline `mod x {` blocks shift the base module."""
    out = []
    for m in re.finditer(r'^([ \t]*)(pub(?:\([^)]*\))?\s+)?use\s+([^;]+);', text, flags=re.M):
        before = text[:m.start()]
        is_test = re.search(r'#\[cfg\(test\)\]\s*mod\s+\w+\s*\{', before) is not None
        inline = len(m.group(1)) > 0  # indented: inside an inline module (tests)
        tree = re.sub(r'\s+as\s+\w+', '', m.group(3))
        out.append((is_test, inline, m.group(2) is not None, re.sub(r'\s+', '', tree)))
    return out

def expand(tree):
    """a::{b,c::{d,e}} -> [[a,b],[a,c,d],[a,c,e]] (segments, `as` dropped)."""
    def rec(t):
        if '{' not in t:
            return [t.split('::')]
        i = t.index('{')
        prefix = [p for p in t[:i].split('::') if p]
        inner = t[i + 1:t.rindex('}')]
        parts, depth, cur = [], 0, ''
        for ch in inner:
            if ch == ',' and depth == 0:
                parts.append(cur); cur = ''
                continue
            depth += ch == '{'
            depth -= ch == '}'
            cur += ch
        if cur:
            parts.append(cur)
        return [prefix + r for p in parts if p for r in rec(p)]
    return rec(tree)

texts = {m: strip_comments(open(os.path.join(root, f)).read()) for m, f in files.items()}
children = {m: set(re.findall(r'^\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+(\w+)\s*;', t, flags=re.M)) for m, t in texts.items()}
reexports = {}  # module -> {name: absolute path list}

def absolute(mod, segs, inline):
    base = mod + (('tests',) if inline else ())
    if segs[0] == 'crate':
        return list(segs[1:])
    if segs[0] in ('super', 'self'):
        cur = list(base)
        while segs and segs[0] in ('super', 'self'):
            if segs[0] == 'super':
                cur = cur[:-1]
            segs = segs[1:]
        return cur + list(segs)
    if segs[0] in children.get(mod, ()):
        return list(mod) + list(segs)
    return None  # extern crate

for mod, text in texts.items():
    reexports[mod] = {}
    for is_test, inline, is_pub, tree in use_items(text):
        if not is_pub:
            continue
        for segs in expand(tree):
            a = absolute(mod, segs, inline)
            if a is not None:
                reexports[mod][segs[-1]] = a

def resolve(path, depth=0):
    """The file defining the item at absolute path `path` (following pub use re-exports)."""
    for k in range(len(path), -1, -1):
        m = tuple(path[:k])
        if m in files:
            rest = path[k:]
            if rest and rest[0] in reexports.get(m, {}) and depth < 10:
                return resolve(reexports[m][rest[0]] + rest[1:], depth + 1)
            return m
    return None

edges = {}
for mod, text in texts.items():
    for is_test, inline, is_pub, tree in use_items(text):
        for segs in expand(tree):
            if segs[-1] == '*':
                segs = segs[:-1]
            a = absolute(mod, segs, inline)
            if a is None:
                continue
            target = resolve(a)
            if target is None or target == mod:
                continue
            kind = 'test' if (is_test or 'test' in files[mod]) else 'code'
            edges.setdefault((mod, target), set()).add(kind)

graph = {m: set() for m in files}
for (a, b) in edges:
    graph[a].add(b)

# Tarjan's strongly connected components.
index, low, stack, on, sccs, c = {}, {}, [], set(), [], count()
def strong(v):
    index[v] = low[v] = next(c); stack.append(v); on.add(v)
    for w in graph[v]:
        if w not in index:
            strong(w); low[v] = min(low[v], low[w])
        elif w in on:
            low[v] = min(low[v], index[w])
    if low[v] == index[v]:
        comp = []
        while True:
            w = stack.pop(); on.discard(w); comp.append(w)
            if w == v:
                break
        sccs.append(comp)
for v in graph:
    if v not in index:
        strong(v)

name = lambda m: files[m]
print(f'{len(files)} files, {len(edges)} file-to-file import edges')
for (a, b), kinds in sorted(edges.items(), key=lambda e: (name(e[0][0]), name(e[0][1]))):
    print(f'  {name(a)} -> {name(b)}' + ('' if 'code' in kinds else '  (tests only)'))
cycles = [s for s in sccs if len(s) > 1]
if cycles:
    for s in cycles:
        print('CYCLE:', ' <-> '.join(sorted(name(m) for m in s)))
    sys.exit(1)
print('no import cycles')
