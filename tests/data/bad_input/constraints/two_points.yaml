version: 1
regions:
  - a: [[1, 1], [10, 1]]
    b: [[1, 1], [10, 1]]
