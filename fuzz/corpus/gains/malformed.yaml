controller: [gamma: 1
