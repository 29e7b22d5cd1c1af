"""Check every Markdown link and image under docs/book/src (and docs/*.md) points to an existing
file, and that #anchors match a heading of the target page (mdBook's id rules)."""
import os, re, sys, unicodedata

ROOT = sys.argv[1] if len(sys.argv) > 1 else "/work/main/docs"
LINK = re.compile(r'(!?)\[((?:[^\[\]]|\[[^\]]*\])*)\]\(([^)\s]+)(?:\s+"[^"]*")?\)')

def heading_ids(path):
    ids, counts = set(), {}
    in_code = False
    for line in open(path, encoding="utf-8"):
        if line.lstrip().startswith("```"):
            in_code = not in_code
            continue
        if in_code:
            continue
        m = re.match(r'^(#{1,6})\s+(.*?)\s*#*\s*$', line)
        if not m:
            continue
        text = m.group(2)
        text = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', text)
        base = "".join(c for c in text.lower().strip()
                       if c.isalnum() or c in "-_ ").replace(" ", "-")
        n = counts.get(base, 0)
        ids.add(base if n == 0 else f"{base}-{n}")
        counts[base] = n + 1
    return ids

def md_files():
    for d, _, fs in os.walk(ROOT):
        if "/book/book" in d or d.startswith(os.path.join(ROOT, "figures")):
            continue
        for f in fs:
            if f.endswith(".md"):
                yield os.path.join(d, f)

bad = 0
checked = 0
for path in md_files():
    text = open(path, encoding="utf-8").read()
    # ignore fenced code
    text_nc = re.sub(r'```.*?```', '', text, flags=re.S)
    text_nc = re.sub(r'`[^`\n]*`', '', text_nc)
    for m in LINK.finditer(text_nc):
        target = m.group(3)
        if re.match(r'^[a-z]+://', target) or target.startswith("mailto:"):
            continue
        checked += 1
        file_part, _, anchor = target.partition("#")
        dest = path if not file_part else os.path.normpath(os.path.join(os.path.dirname(path), file_part))
        if not os.path.exists(dest):
            print(f"{path}: missing {target}")
            bad += 1
            continue
        if anchor and dest.endswith(".md"):
            if anchor not in heading_ids(dest):
                print(f"{path}: no heading #{anchor} in {os.path.relpath(dest, ROOT)}")
                bad += 1
print(f"{checked} links and images checked, {bad} bad")
sys.exit(1 if bad else 0)
