-- 0003: which executor a job asked for and the Slurm job that runs it.
--   executor_request  the study's "executor" block as canonical JSON ({"kind": "slurm", ...});
--                     NULL: the daemon's default executor
--   slurm_job_id      the Slurm job id of the job's current (or last) run under Slurm, kept so
--                     that a restarted daemon adopts the running Slurm job instead of
--                     submitting it again
ALTER TABLE jobs ADD COLUMN executor_request TEXT;
ALTER TABLE jobs ADD COLUMN slurm_job_id INTEGER;
