suite: x
scenarioz: []
