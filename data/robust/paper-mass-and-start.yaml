# A robust set for tuner --robust: the paper scenario with the plant's masses
# +/-10 % (the controller keeps its nominal model) and the end effector starting
# 2 cm before / after the reference start. Worst case over the members.
aggregate: worst
members:
  - name: nominal
  - name: mass-10%
    mass_scale: 0.9
  - name: mass+10%
    mass_scale: 1.1
  - name: start-2cm
    initial_offset_m: -0.02
  - name: start+2cm
    initial_offset_m: 0.02
