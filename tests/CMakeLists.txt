# Unit tests (GoogleTest) and regression runs of the sph executable.
find_package(GTest REQUIRED)
