#!/usr/bin/env python3
"""House rule: no function in core/, platform/ or firmware-app/ is longer than 150 lines.

    scripts/check-function-length.py [--max N] [DIR ...]

Lists every function body (a brace block opened by a function definition at namespace or
class scope, lambdas inside counted with it) longer than N lines and exits 1 if there is
one. A lexer skips comments, strings, character and raw string literals; a block is a
function body when the text before its brace ends in a parameter list (with const,
noexcept, override, a trailing return type or a constructor's initialiser list after it).
clang-tidy's readability-function-size (LineThreshold 150) gives the same list on this
tree; this script is the fast check the test suite runs.
"""
import os
import re
import sys

SCOPE_WORDS = re.compile(r"\b(namespace|class|struct|union|enum)\b")


def strip(text):
    """Comments and literals blanked out (newlines kept), so braces can be counted."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c == "R" and text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            k = text.find("(", i)
            delim = text[i + 2:k]
            j = text.find(")" + delim + '"', k)
            j = n if j < 0 else j + len(delim) + 2
            out.append('""' + "\n" * text.count("\n", i, j))
            i = j
        elif c == '"' or (c == "'" and not (i > 0 and text[i - 1].isalnum())):  # digit separators: 1'000
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def is_function_head(head):
    """`head`: the code between the previous ; { or } and a {."""
    h = " ".join(head.split())
    if not h or "=" in h.split("(")[0] and "operator" not in h:
        return False  # an initialiser: int a[] = {...}
    if SCOPE_WORDS.search(h.split("(")[0]) or h.startswith("extern"):
        return False
    # Drop a constructor's initialiser list: "...) : a(x), b{y}" -> "...)".
    depth = 0
    for k, ch in enumerate(h):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif ch == ":" and depth == 0 and h[k - 1:k + 1] != "::" and h[k:k + 2] != "::" and h[:k].rstrip().endswith(")"):
            h = h[:k].rstrip()
            break
    h = re.sub(r"\s*->\s*[\w:<>,\s*&]+$", "", h)  # trailing return type
    h = re.sub(r"(\s*\b(const|noexcept|override|final|mutable)\b(\([^)]*\))?)+$", "", h)
    return h.endswith(")") and not re.search(r"\b(if|for|while|switch|catch|return)\s*\($", h.split("(")[0] + "(")


def long_functions(path, limit):
    text = strip(open(path, encoding="utf-8").read())
    found = []
    stack = []  # per open brace: (kind, line) with kind 'scope', 'function' or 'block'
    last = 0  # where the current statement began
    line = 1
    for i, ch in enumerate(text):
        if ch == "\n":
            line += 1
        elif ch == "{":
            head = text[last:i]
            inside_function = any(entry[0] == "function" for entry in stack)
            kind = "block"
            if not inside_function:
                kind = "function" if is_function_head(head) else "scope"
            name = ""
            if kind == "function":
                m = re.search(r"([~\w:]+|operator\s*\S+)\s*\((?:[^()]|\([^()]*\))*\)[^()]*$", " ".join(head.split()))
                name = m.group(1) if m else head.strip()[:40]
            stack.append((kind, line, name))
            last = i + 1
        elif ch == "}":
            if stack:
                kind, start, name = stack.pop()
                if kind == "function" and line - start + 1 > limit:
                    found.append((path, start, line - start + 1, name))
            last = i + 1
        elif ch == ";":
            last = i + 1
    return found


def main(argv):
    limit = 150
    if len(argv) > 1 and argv[0] == "--max":
        limit, argv = int(argv[1]), argv[2:]
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    dirs = argv or [os.path.join(root, d) for d in ("core", "platform", "firmware-app")]
    found = []
    for d in dirs:
        for base, _, files in os.walk(d):
            for f in sorted(files):
                if f.endswith((".cpp", ".hpp", ".h", ".cc")):
                    found += long_functions(os.path.join(base, f), limit)
    for path, start, n, name in found:
        print(f"{os.path.relpath(path, root)}:{start}: {name}: {n} lines (the house rule is at most {limit})")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
