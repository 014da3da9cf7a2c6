{controller: {type: adaptive, gamma: 5, kd: 15, mb: 0.5}, source: flow}
