#pragma once
// Test helper: this test program replaces global operator new to count allocations.
namespace rowfeed::plant::test {
long allocations();
}
