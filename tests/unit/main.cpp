// GoogleTest main that brings PETSc (and MPI) up for the tests that need a communicator.
#include <gtest/gtest.h>
#include <petscsys.h>

int main(int argc, char **argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (PetscInitialize(&argc, &argv, nullptr, nullptr)) return 1;
  const int rc = RUN_ALL_TESTS();
  PetscFinalize();
  return rc;
}
