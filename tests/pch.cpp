// The file that fflight_test_pch compiles to make the tests' precompiled
// headers (tests/CMakeLists.txt); the test files reuse them.
