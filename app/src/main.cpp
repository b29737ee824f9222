// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include <cstdio>

int main()
{
	std::puts("timeslice");
	return 0;
}
