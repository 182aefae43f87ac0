#!/usr/bin/env python3
"""Edits a TOML config as an installer would by hand: sets KEY in [SECTION] (the line
replaced where the key is, else added under the section, or a new section at the end),
keeping every other line and comment.

  edit-config.py FILE SECTION.KEY=VALUE ...     (VALUE in TOML: 3, true, "as-is")
"""
import re
import sys


def edit(lines, section, key, value):
    current, header_at, end_at = None, None, len(lines)
    for i, line in enumerate(lines):
        m = re.match(r"\s*\[([^\]]+)\]", line)
        if m:
            if current == section:
                end_at = i
                break
            current = m.group(1).strip()
            if current == section:
                header_at = i
            continue
        if current == section and re.match(rf"\s*{re.escape(key)}\s*=", line):
            comment = line[line.index("#"):] if "#" in line.split("=", 1)[1] else ""
            lines[i] = f"{key} = {value}" + (f"   {comment}" if comment else "") + "\n"
            return
    if header_at is None:
        lines.append(f"\n[{section}]\n{key} = {value}\n")
        return
    while end_at > header_at + 1 and not lines[end_at - 1].strip():
        end_at -= 1
    lines.insert(end_at, f"{key} = {value}\n")


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    with open(sys.argv[1]) as f:
        lines = f.readlines()
    for arg in sys.argv[2:]:
        target, value = arg.split("=", 1)
        section, key = target.rsplit(".", 1)
        edit(lines, section, key, value)
    with open(sys.argv[1], "w") as f:
        f.writelines(lines)


if __name__ == "__main__":
    main()
