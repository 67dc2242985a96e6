-- 0002: stored SVG plots per job; the queue index orders queued jobs by age.

CREATE TABLE plots (
  job  INTEGER NOT NULL REFERENCES jobs (key) ON DELETE CASCADE,
  name TEXT    NOT NULL,
  svg  TEXT    NOT NULL,
  PRIMARY KEY (job, name)
) WITHOUT ROWID;

DROP INDEX jobs_state;
CREATE INDEX jobs_state_created ON jobs (state, created_at);
CREATE INDEX study_jobs_position ON study_jobs (study, position);
