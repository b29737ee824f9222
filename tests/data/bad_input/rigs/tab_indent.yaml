version: 1
name: tabs
cameras:
	- { id: a, backend: virtual }
