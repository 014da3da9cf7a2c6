source: x
