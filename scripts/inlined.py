"""Where a render's cost goes, by the functions inlined into the hot code: each count of the
binary's own code (callgrind's instructions, or perf's samples) is attributed, with
addr2line -i, to the whole chain of functions inlined at its address, and summed by the two
outermost of radiant's own functions below the AVX2 or AVX-512 trampoline's closure (for
example `vpl_sums > cull`). Called by scripts/callgrind-inlined and scripts/perf-inlined.

    inlined.py callgrind PROFILE BINARY
    inlined.py perf PERF_DATA BINARY

INLINED_DEPTH=N in the environment sums by the N outermost functions (default 2), for example
3 for `camera_octet > lane > next_2d`; the second table then lists 60 rows, not 25.
"""
import collections, os, re, signal, subprocess, sys
signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # quietly, into `| head`
mode, profile, binary = sys.argv[1], sys.argv[2], sys.argv[3]
depth = max(2, int(os.environ.get('INLINED_DEPTH', '2')))


def callgrind_counts():
    """Per-instruction counts of the binary's own code, and the run's total."""
    # Per-instruction counts of the binary's own code ("positions: instr line": an address is
    # absolute or relative to the previous one; the line after calls= is a call's inclusive cost).
    names = {'ob': {}, 'fn': {}}
    counts, total = collections.Counter(), 0
    ob, addr, after_call = None, 0, False
    for line in open(profile):
        m = re.match(r'(c?)(ob|fn)=\((\d+)\)(.*)', line)
        if m:
            table = names[m.group(2)]
            if m.group(4).strip():
                table[m.group(3)] = m.group(4).strip()
            if not m.group(1) and m.group(2) == 'ob':
                ob = table[m.group(3)]
            continue
        if line.startswith('summary:'):
            total = int(line.split()[1])
            continue
        if line.startswith('calls='):
            after_call = True
            continue
        m = re.match(r'^(0x[0-9a-f]+|[+-]\d+|\*)\s+\S+\s+(\d+)', line)
        if not m:
            continue
        a = m.group(1)
        if a.startswith('0x'):
            addr = int(a, 16)
        elif a[0] in '+-':
            addr += int(a)
        if after_call:
            after_call = False
        elif ob == binary:
            counts[addr] += int(m.group(2))
    return counts, total, {}


def perf_counts():
    """Samples by address in the binary (as its file's virtual addresses), the total, and the
    samples of every other object (Embree, libc, the kernel)."""
    out = subprocess.run(['perf', 'script', '-i', profile, '-F', 'ip,dso', '--show-mmap-events', '-G'],
                         capture_output=True, text=True, check=True).stdout
    # Executable mappings of the binary: start, end, file offset of the start.
    maps, counts, others = [], collections.Counter(), collections.Counter()
    name = os.path.basename(binary)
    for line in out.splitlines():
        m = re.search(r'PERF_RECORD_MMAP2? .*\[(0x[0-9a-f]+)\((0x[0-9a-f]+)\) @ (0x[0-9a-f]+|0)'
                      r' .*\]: r-xp (\S+)', line)
        if m:
            if os.path.basename(m.group(4)) == name:
                start, length, offset = (int(m.group(k), 16) for k in (1, 2, 3))
                maps.append((start, start + length, offset))
            continue
        m = re.match(r'\s*([0-9a-f]+)\s+\((.*)\)\s*$', line)
        if not m:
            continue
        ip, dso = int(m.group(1), 16), m.group(2)
        mapping = next((mp for mp in maps if mp[0] <= ip < mp[1]), None)
        if os.path.basename(dso) == name and mapping:
            counts[ip - mapping[0] + mapping[2]] += 1
        else:
            others[os.path.basename(dso)] += 1
    # File offsets to virtual addresses, by the LOAD segments (addr2line takes the latter).
    segments = re.findall(r'LOAD\s+(0x[0-9a-f]+) (0x[0-9a-f]+) 0x[0-9a-f]+ (0x[0-9a-f]+)',
                          subprocess.run(['readelf', '-lW', binary], capture_output=True,
                                         text=True, check=True).stdout)
    segments = [tuple(int(v, 16) for v in s) for s in segments]

    def virtual(offset):
        for file_offset, address, size in segments:
            if file_offset <= offset < file_offset + size:
                return offset - file_offset + address
        return offset

    by_address = collections.Counter()
    for offset, c in counts.items():
        by_address[virtual(offset)] += c
    return by_address, sum(counts.values()) + sum(others.values()), others


counts, total, others = callgrind_counts() if mode == 'callgrind' else perf_counts()

# The chain of functions inlined at every address, innermost first, each with the file its
# code at that address is in (addr2line prints a frame's own line: for the inner frames, where
# they call the next one in). Functions of the standard library and of crates (their files are
# under the toolchain's or cargo's source trees) are not named: their cost goes to the caller.
query = ''.join(f'{a:#x}\n' for a in counts)
lines = subprocess.run(['addr2line', '-f', '-i', '-C', '-a', '-e', binary], input=query,
                       capture_output=True, text=True, check=True).stdout.splitlines()
chains, chain = {}, None
i = 0
while i < len(lines):
    if lines[i].startswith('0x'):
        chain = chains.setdefault(int(lines[i], 16), [])
        i += 1
        continue
    name, where = lines[i], lines[i + 1] if i + 1 < len(lines) else ''
    while True:  # generic arguments, however nested
        shorter = re.sub(r'<[^<>]*>', '', name)
        if shorter == name:
            break
        name = shorter
    foreign = where.startswith('/rustc/') or '/.cargo/registry/' in where
    chain.append(None if foreign else name.replace('radiant::', ''))
    i += 2

outer, pair = collections.Counter(), collections.Counter()
for a, c in counts.items():
    chain = chains.get(a, [])
    inside = bool(chain) and any(t in (chain[-1] or '') for t in ('avx2_fma_trampoline', 'avx512_trampoline'))
    # Below the trampoline and its closure, or the whole chain of code not inlined into it.
    own = [n for n in (chain[:-2] if inside else chain) if n]
    if not own:
        outer['the trampoline closure itself' if inside else '(outside the trampoline) ?'] += c
        continue
    top = own[-1] if inside else '(outside the trampoline) ' + own[-1]
    outer[top] += c
    inner = own[-2:-depth - 1:-1]  # the next depth − 1 functions inward
    pair[top + (''.join(' > ' + n for n in inner) if inner else ' (own lines)')] += c
binary_total = sum(counts.values())
if mode == 'callgrind':
    unit = 'instructions'
    value = lambda c: f'{c / 1e6:.1f} M'
    print(f'{os.path.basename(binary)}: {total / 1e6:.1f} M instructions, '
          f'{binary_total / 1e6:.1f} M of them in its own code')
else:
    unit = 'share of samples'
    value = lambda c: f'{100 * c / max(total, 1):.2f} %'
    print(f'{os.path.basename(binary)}: {total} samples, {value(binary_total)} of them in its own '
          'code')
    print('\n| object | share of samples |\n|---|---:|')
    for n, c in others.most_common(6):
        print(f'| `{n}` | {value(c)} |')
print(f'\n| function (outermost of its own) | {unit} |\n|---|---:|')
for n, c in outer.most_common(15):
    print(f'| `{n}` | {value(c)} |')
print(f'\n| function > the function inlined into it | {unit} |\n|---|---:|')
for n, c in pair.most_common(25 if depth == 2 else 60):
    print(f'| `{n}` | {value(c)} |')
