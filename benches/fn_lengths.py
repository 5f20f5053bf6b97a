#!/usr/bin/env python3
"""The longest functions of the given Rust files: lines from a `fn` line to the closing
brace at its indentation. Usage: python3 benches/fn_lengths.py $(find src -name '*.rs')"""
import re,sys,glob
res=[]
for f in sys.argv[1:]:
    lines=open(f).read().split('\n')
    for i,l in enumerate(lines):
        m=re.match(r'^(\s*)(pub(\([a-z]+\))? )?(unsafe )?fn (\w+)',l)
        if m:
            ind=m.group(1)
            for j in range(i,len(lines)):
                if lines[j]==ind+'}':
                    res.append((j-i+1,f,m.group(5))); break
res.sort(reverse=True)
for r in res[:int(10)]: print(*r)
