# Catch2 tests, registered with CTest.
