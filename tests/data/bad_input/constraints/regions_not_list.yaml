version: 1
regions: 7
