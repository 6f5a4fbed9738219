#!/usr/bin/env python3
"""Draws docs/figures/measurement_geometry.svg, the step measurement of docs/guide.md (a
stationary robot S, a mover M, the range r and the bearings alpha_s, alpha_t, counter-clockwise).

    python3 xtask/scripts/measurement_geometry.py [OUT.svg]
"""
import math
W,H=780,460
def P(x,y): return (60+x*40, H-90-y*40)   # world metres -> px (y up)
S=(2.5,1.2); th_s=math.radians(0)
M=(10.5,6.0); th_m=math.radians(150)
r=math.hypot(M[0]-S[0],M[1]-S[1])
bear_sm=math.atan2(M[1]-S[1],M[0]-S[0])
alpha_s=bear_sm-th_s
bear_ms=math.atan2(S[1]-M[1],S[0]-M[0])
alpha_t=(bear_ms-th_m+math.pi)%(2*math.pi)-math.pi
out=[]
A=out.append
A(f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="14">')
A('<title>The step measurement: range r and bearings α_s, α_t between the stationary robot S and the mover M</title>')
A('<defs><marker id="a" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="context-stroke"/></marker></defs>')
A(f'<rect width="{W}" height="{H}" fill="white"/>')
A(f'<text x="{W/2}" y="24" text-anchor="middle" font-size="16">What a step measures (angles counter-clockwise, REP-103)</text>')
# world axes
ox,oy=P(0,0)
A(f'<line x1="{ox}" y1="{oy}" x2="{ox+60}" y2="{oy}" stroke="#555" marker-end="url(#a)"/><text x="{ox+64}" y="{oy+5}" fill="#555">x</text>')
A(f'<line x1="{ox}" y1="{oy}" x2="{ox}" y2="{oy-60}" stroke="#555" marker-end="url(#a)"/><text x="{ox-5}" y="{oy-66}" fill="#555">y</text>')
A(f'<text x="{ox+6}" y="{oy+18}" fill="#555">world frame</text>')
def robot(c, th, colour, name, label_dx, label_dy):
    x,y=P(*c)
    pts=[]
    for ang,rad in [(0,22),(140,14),(-140,14)]:
        a=th+math.radians(ang)
        pts.append(f'{x+rad*math.cos(a):.1f},{y-rad*math.sin(a):.1f}')
    A(f'<polygon points="{" ".join(pts)}" fill="{colour}" fill-opacity="0.25" stroke="{colour}" stroke-width="2"/>')
    hx,hy=x+70*math.cos(th),y-70*math.sin(th)
    A(f'<line x1="{x}" y1="{y}" x2="{hx:.1f}" y2="{hy:.1f}" stroke="{colour}" stroke-width="2" marker-end="url(#a)"/>')
    A(f'<text x="{hx+6:.1f}" y="{hy-4:.1f}" fill="{colour}">heading θ</text>')
    A(f'<text x="{x+label_dx}" y="{y+label_dy}" fill="{colour}" font-weight="bold">{name}</text>')
    return x,y
sx,sy=robot(S,th_s,'#1f77b4','S: stationary (x_s, y_s, θ_s)',-60,34)
mx,my=robot(M,th_m,'#2ca02c','M: mover',14,30)
# range line
A(f'<line x1="{sx}" y1="{sy}" x2="{mx}" y2="{my}" stroke="black" stroke-dasharray="6 4"/>')
A(f'<text x="{(sx+mx)/2+8:.1f}" y="{(sy+my)/2+18:.1f}">r</text>')
def arc(cx,cy,rad,a0,a1,colour,label):
    # ccw from a0 to a1 (world angles), drawn in svg (y flipped)
    steps=40
    pts=[]
    for i in range(steps+1):
        a=a0+(a1-a0)*i/steps
        pts.append(f'{cx+rad*math.cos(a):.1f},{cy-rad*math.sin(a):.1f}')
    A(f'<polyline points="{" ".join(pts)}" fill="none" stroke="{colour}" stroke-width="2" marker-end="url(#a)"/>')
    am=(a0+a1)/2
    A(f'<text x="{cx+(rad+14)*math.cos(am)-8:.1f}" y="{cy-(rad+14)*math.sin(am)+5:.1f}" fill="{colour}" font-weight="bold">{label}</text>')
arc(sx,sy,64,th_s,th_s+alpha_s,'#d62728','α_s')
arc(mx,my,58,th_m,th_m+alpha_t,'#9467bd','α_t')
A(f'<text x="20" y="{H-46}">r: range from S to M. α_s: bearing of M seen from S, counter-clockwise from S\'s heading.</text>')
A(f'<text x="20" y="{H-28}">α_t: bearing of S seen from M, counter-clockwise from M\'s heading. M\'s heading relative to S\'s:</text>')
A(f'<text x="20" y="{H-10}">ψ = α_s + π − α_t (eq. 31). Here α_s = {math.degrees(alpha_s):.0f}°, α_t = {math.degrees(alpha_t):.0f}°, so ψ = {math.degrees(alpha_s+math.pi-alpha_t)%360:.0f}° = θ_M − θ_S.</text>')
A('</svg>')
import sys; open(sys.argv[1] if len(sys.argv) > 1 else 'docs/figures/measurement_geometry.svg','w').write('\n'.join(out)+'\n')
print(math.degrees(alpha_s), math.degrees(alpha_t), math.degrees(th_m-th_s), r)
