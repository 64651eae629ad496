#!/usr/bin/env python3
"""Writes a synthetic OSM XML town of N 20 m buildings (4 nodes each, building:levels=3) on a
grid from 49.0, 11.0: a file as large as a regional extract, for scripts/dev/osm_memory.sh.

usage: python3 scripts/dev/osm_town.py N OUT.osm
"""
import sys
n=int(sys.argv[1]); side=int(n**0.5)+1
out=open(sys.argv[2],'w')
out.write('<?xml version="1.0" encoding="UTF-8"?>\n<osm version="0.6" generator="synthetic">\n')
d=0.00018  # ~20 m
for i in range(n):
    r,c=divmod(i,side); lat=49.0+r*d*2; lon=11.0+c*d*3
    for k,(a,b) in enumerate([(0,0),(0,d),(d,d),(d,0)]):
        out.write(f' <node id="{i*4+k+1}" version="1" lat="{lat+a:.7f}" lon="{lon+b:.7f}"/>\n')
for i in range(n):
    out.write(f' <way id="{i+1}" version="1">\n')
    for k in [0,1,2,3,0]: out.write(f'  <nd ref="{i*4+k+1}"/>\n')
    out.write('  <tag k="building" v="yes"/>\n  <tag k="building:levels" v="3"/>\n </way>\n')
out.write('</osm>\n')
