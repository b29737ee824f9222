regions: [[[ {
