// sph: the driver. Every choice comes from the PETSc options database (DESIGN §10); run with
// -help for the full list with defaults.
#include <malloc.h>
#include <petscts.h>
#include <sys/stat.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "sph/config.hpp"
#include "sph/integrator.hpp"
#include "sph/log.hpp"
#include "sph/scene.hpp"
#include "sph/simulation.hpp"
#include "sph/snapshot.hpp"
#include "sph/simd.hpp"
#include "sph/version.hpp"

static const char help[] =
    "sph: smoothed particle hydrodynamics on PETSc (DMSwarm particles, DMDA cells, TS integrators).\n"
    "Usage: sph -options_file options/sod3d.opts [-option value ...]\n\n";

namespace {

/// PETSc's parse errors of its own options ("Input string abc has no numeric value", "Unknown logical
/// value: abc") do not say which option: the options whose value is that string, or "".
std::string options_with_value(const char *mess) {
  const std::string m = mess ? mess : "", in = "Input string ", logical = "Unknown logical value: ";
  std::string value;
  if (m.rfind(in, 0) == 0 && m.find(" has no ") != std::string::npos)
    value = m.substr(in.size(), m.find(" has no ") - in.size());
  else if (m.rfind(logical, 0) == 0)
    value = m.substr(logical.size());
  if (value.empty()) return "";
  std::string names;
  for (const auto &kv : sph::options_as_pairs())
    if (kv.second == value) names += (names.empty() ? "-" : "/-") + kv.first;
  return names;
}

/// Prints the first message of an error as one line (rank 0 for collective errors) and stays
/// silent on the traceback, so bad input yields exactly one clear line.
PetscErrorCode one_line_error_handler(MPI_Comm comm, int line, const char *func, const char *file, PetscErrorCode n,
                                      PetscErrorType p, const char *mess, void *) {
  if (p != PETSC_ERROR_INITIAL) return n;
  int rank = 0, flag = 0;
  MPI_Initialized(&flag);
  if (flag && comm != MPI_COMM_NULL && comm != PETSC_COMM_SELF) MPI_Comm_rank(comm, &rank);
  if (rank != 0) return n;
  const bool user = n == PETSC_ERR_USER || n == PETSC_ERR_ARG_OUTOFRANGE || n == PETSC_ERR_FILE_OPEN ||
                    n == PETSC_ERR_FILE_READ || n == PETSC_ERR_FILE_UNEXPECTED || n == PETSC_ERR_ARG_WRONG ||
                    n == PETSC_ERR_NOT_CONVERGED /* the in-run stops, each with its diagnosis */ ||
                    n == PETSC_ERR_ARG_UNKNOWN_TYPE; // -ts_type, -ii_ksp_type, ... not one PETSc knows
  const std::string named = options_with_value(mess);
  if (!named.empty())
    std::fprintf(stderr, "sph: error: %s: %s\n", named.c_str(), mess);
  else if (user)
    std::fprintf(stderr, "sph: error: %s\n", mess ? mess : "(no message)");
  else
    std::fprintf(stderr, "sph: error: %s [PETSc error %d in %s at %s:%d]\n", mess ? mess : "(no message)",
                 static_cast<int>(n), func, file, line);
  std::fflush(stderr);
  return n;
}

/// -options_file is processed inside PetscInitialize, which prints a traceback for a missing file;
/// check it first so the user gets one line.
bool options_files_exist(int argc, char **argv) {
  for (int i = 1; i + 1 < argc; ++i)
    if (!std::strcmp(argv[i], "-options_file")) {
      struct stat st;
      if (stat(argv[i + 1], &st) != 0 || !S_ISREG(st.st_mode)) {
        std::fprintf(stderr, "sph: error: -options_file %s: no such file\n", argv[i + 1]);
        return false;
      }
    }
  return true;
}

PetscErrorCode run() {
  PetscFunctionBeginUser;
  PetscBool version = PETSC_FALSE;
  PetscCall(PetscOptionsHasName(nullptr, nullptr, "-version", &version));
  if (version) { // PETSc has printed its banner; say ours and stop without running
    std::string libs;
    for (const auto &lv : sph::library_versions())
      libs += (libs.empty() ? "" : ", ") + lv.first + " " + lv.second;
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "sph %s (%s): %s; built for -march=%s, pair selection: %s\n",
                          sph::kVersion, sph::kGitHash, libs.c_str(), sph::kArch,
                          sph::simd::paths_here().c_str()));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  sph::Config cfg;
  PetscCall(sph::import_restart_options(PETSC_COMM_WORLD)); // -restart: the stored run's options first
  PetscCall(cfg.from_options(PETSC_COMM_WORLD));
  std::unique_ptr<sph::Scene> scene = sph::make_scene(cfg.scene);
  if (cfg.help) {
    // Let TS list its options too, then stop without running.
    PetscCall(sph::register_kdk());
    TS ts;
    PetscCall(TSCreate(PETSC_COMM_WORLD, &ts));
    PetscCall(TSSetType(ts, sph::TSKDK));
    PetscCall(TSSetFromOptions(ts));
    PetscCall(TSDestroy(&ts));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(sph::run_simulation(PETSC_COMM_WORLD, cfg, *scene));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The spellings users type for help and version (--help, -h, --version) as PETSc's -help / -version,
/// which print and stop without running.
void normalise_help_and_version(int argc, char **argv) {
  static char help_opt[] = "-help", version_opt[] = "-version";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) argv[i] = help_opt;
    else if (!std::strcmp(argv[i], "--version")) argv[i] = version_opt;
  }
}

} // namespace

int main(int argc, char **argv) {
  normalise_help_and_version(argc, argv);
  int mpi_init = 0;
  if (!options_files_exist(argc, argv)) {
    MPI_Initialized(&mpi_init);
    return 1;
  }
  // Keep freed large blocks in the heap: every evaluation rebuilds big frame arrays, and returning
  // them to the OS made each evaluation pay the page faults again (measured up to 30% of a step).
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  PetscErrorCode ierr = PetscInitialize(&argc, &argv, nullptr, help);
  if (ierr) return 1;
  PetscPushErrorHandler(one_line_error_handler, nullptr);
  ierr = run();
  PetscPopErrorHandler();
  PetscFinalize();
  return ierr ? 1 : 0;
}
