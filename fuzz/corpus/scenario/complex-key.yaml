? [a, b]
: 1
controller:
  ? {x: 1}
  : 2
