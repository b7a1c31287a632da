#!/usr/bin/env python3
"""Check the relative links of the project's Markdown documentation.

Every relative Markdown link ``[text](target)`` in README.md and docs/*.md (or in the files named on
the command line) must name a file or folder that exists, relative to the linking file; a
``#fragment`` on a Markdown target must name one of that file's headings (GitHub's anchor rules),
and so must a bare ``#fragment`` (a heading of the linking file). Text in fenced code blocks and
inline code is not a link and is skipped; absolute URLs (``http:``, ``https:``, ``mailto:``) are
not checked (the tests run offline).

    scripts/check_doc_links.py [--root DIR] [FILE.md ...]
    scripts/check_doc_links.py --self-test

Exit status 0 when every link resolves, 1 when one does not (each printed as FILE:LINE: target:
problem), 2 on a usage error or an unreadable file.
"""

import argparse
import os
import re
import sys
import tempfile

LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^\s*(```|~~~)")
INLINE_CODE = re.compile(r"(`+)(?:(?!\1).)+\1")
HEADING = re.compile(r"^\s{0,3}#{1,6}\s+(.*?)\s*#*\s*$")


def slug(heading):
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text only
    text = text.replace("`", "").strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path):
    found = set()
    counts = {}
    in_fence = False
    with open(path, encoding="utf-8") as f:
        for line in f:
            if FENCE.match(line):
                in_fence = not in_fence
                continue
            if in_fence:
                continue
            m = HEADING.match(line)
            if m:
                base = slug(m.group(1))
                n = counts.get(base, 0)
                counts[base] = n + 1
                found.add(base if n == 0 else f"{base}-{n}")
    return found


def links(path):
    """(line number, target) of every Markdown link outside code."""
    in_fence = False
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            if FENCE.match(line):
                in_fence = not in_fence
                continue
            if in_fence:
                continue
            for m in LINK.finditer(INLINE_CODE.sub("", line)):
                yield number, m.group(1)


def check(files):
    problems = []
    anchor_cache = {}
    for doc in files:
        for number, target in links(doc):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE):
                continue  # http:, https:, mailto:
            path_part, _, fragment = target.partition("#")
            resolved = os.path.normpath(os.path.join(os.path.dirname(doc), path_part)) if path_part else doc
            if not os.path.exists(resolved):
                problems.append(f"{doc}:{number}: {target}: no such file or folder ({resolved})")
                continue
            if fragment and resolved.endswith(".md") and os.path.isfile(resolved):
                if resolved not in anchor_cache:
                    anchor_cache[resolved] = anchors(resolved)
                if fragment not in anchor_cache[resolved]:
                    problems.append(f"{doc}:{number}: {target}: no heading with anchor #{fragment} in {resolved}")
    return problems


def default_files(root):
    files = [os.path.join(root, "README.md")]
    docs = os.path.join(root, "docs")
    if os.path.isdir(docs):
        files += sorted(os.path.join(docs, n) for n in os.listdir(docs) if n.endswith(".md"))
    return files


def self_test():
    """The checker must fail on a broken link and pass on good ones."""
    with tempfile.TemporaryDirectory() as tmp:
        os.makedirs(os.path.join(tmp, "docs"))
        os.makedirs(os.path.join(tmp, "results", "x"))
        with open(os.path.join(tmp, "results", "x", "rec.json"), "w") as f:
            f.write("{}\n")
        with open(os.path.join(tmp, "docs", "b.md"), "w") as f:
            f.write("# Title\n\n## The viewer (`viewer.html`)\n")
        good = os.path.join(tmp, "README.md")
        with open(good, "w") as f:
            f.write("See [rec](results/x/rec.json), [b](docs/b.md#the-viewer-viewerhtml),\n"
                    "[web](https://example.org/none) and `[not a link](missing.md)`.\n"
                    "```\n[in a fence](missing.md)\n```\n")
        bad_file = os.path.join(tmp, "docs", "bad.md")
        with open(bad_file, "w") as f:
            f.write("A [record](../results/x/missing.json) that is not there.\n")
        bad_anchor = os.path.join(tmp, "docs", "anchor.md")
        with open(bad_anchor, "w") as f:
            f.write("A [heading](b.md#no-such-heading) that is not there.\n")
        failures = []
        if check([good]):
            failures.append(f"good links reported: {check([good])}")
        p = check([bad_file])
        if len(p) != 1 or "missing.json" not in p[0] or ":1:" not in p[0]:
            failures.append(f"missing file not reported as one problem on line 1: {p}")
        p = check([bad_anchor])
        if len(p) != 1 or "no-such-heading" not in p[0]:
            failures.append(f"missing anchor not reported: {p}")
        if len(check(default_files(tmp))) != 2:
            failures.append(f"default file set: {check(default_files(tmp))}")
    for failure in failures:
        print(f"check_doc_links self-test: {failure}", file=sys.stderr)
    return 1 if failures else 0


def main():
    parser = argparse.ArgumentParser(description="Check relative links in the Markdown docs.")
    parser.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."),
                        help="repository root (default: the one this script is in)")
    parser.add_argument("--self-test", action="store_true", help="check the checker on temporary files")
    parser.add_argument("files", nargs="*", help="Markdown files (default: README.md and docs/*.md)")
    args = parser.parse_args()
    if args.self_test:
        return self_test()
    files = args.files or default_files(os.path.normpath(args.root))
    for f in files:
        if not os.path.isfile(f):
            print(f"check_doc_links: {f}: no such file", file=sys.stderr)
            return 2
    try:
        problems = check(files)
    except (OSError, UnicodeDecodeError) as e:
        print(f"check_doc_links: {e}", file=sys.stderr)
        return 2
    for p in problems:
        print(p, file=sys.stderr)
    print(f"check_doc_links: {len(files)} files, {len(problems)} broken links")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
