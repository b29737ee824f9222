version: 1
regions: []
