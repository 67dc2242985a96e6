#pragma once
/// Starting LAMMPS as a child process: which programs (environment), the command line
/// (mpirun locally, srun --mpi=pmix inside a Slurm job, lmp alone for one rank), and a run
/// that can be watched and cancelled.

#include <functional>
#include <string>
#include <vector>

namespace granular::lammps {

/// The programs that start LAMMPS, from the environment:
///   GRANULAR_LMP          the LAMMPS executable (default `lmp`)
///   GRANULAR_MPIRUN       the MPI launcher outside Slurm (default `mpirun`)
///   GRANULAR_MPIRUN_ARGS  extra launcher arguments, split at spaces (e.g. `--oversubscribe`)
///   GRANULAR_SRUN         the launcher inside a Slurm job (default `srun`)
///   SLURM_JOB_ID          set: inside a Slurm allocation, launch with `srun --mpi=pmix`
struct LaunchConfig {
  std::string lmp = "lmp";
  std::string mpirun = "mpirun";
  std::vector<std::string> mpirunArgs;
  std::string srun = "srun";
  bool insideSlurm = false;

  static LaunchConfig fromEnvironment();
};

/// The command line that runs `deck` on `ranks` MPI ranks, logging to `log` (screen off):
/// `lmp -in DECK ...` for one rank outside Slurm, `mpirun [ARGS] -np K lmp ...` for more,
/// `srun --mpi=pmix -n K lmp ...` inside Slurm.
std::vector<std::string> launchCommand(const LaunchConfig& config, int ranks,
                                       const std::string& deck, const std::string& log);

/// The full path of `program` (as given if it holds a '/', else searched on PATH), or "" when
/// it is not an executable file.
std::string findExecutable(const std::string& program);

/// How a child process ended.
struct ProcessOutcome {
  int exitCode = -1;  ///< exit status, or -1 if killed by a signal
  int signal = 0;     ///< the signal that killed it (0 if it exited)
  bool cancelled = false;
  double wallSeconds = 0.0;
};

/// Runs `argv` in `directory` in its own process group, stdout and stderr to `outputFile`
/// (relative to `directory`). Every ~100 ms it calls `poll` (e.g. to read the log) and asks
/// `cancelled`; when that says yes, the group gets SIGTERM, then SIGKILL after 5 s. Throws
/// std::runtime_error if the process cannot be started.
ProcessOutcome runProcess(const std::vector<std::string>& argv, const std::string& directory,
                          const std::string& outputFile, const std::function<void()>& poll,
                          const std::function<bool()>& cancelled);

}  // namespace granular::lammps
