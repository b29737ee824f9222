version: 2
regions: []
