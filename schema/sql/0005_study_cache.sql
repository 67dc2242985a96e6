-- 0005: a study's aggregated responses (its results, plots and report) as the daemon made them,
--   under the fingerprint they were made at (the daemon's build and Store::studyFingerprint):
--   a restarted daemon serves them without recomputing; a job that finishes, fails or is
--   requeued changes the fingerprint, and the next request makes them afresh. Deleted with the
--   study.
CREATE TABLE study_cache (
  study INTEGER NOT NULL REFERENCES studies(key) ON DELETE CASCADE,
  name TEXT NOT NULL,
  fingerprint TEXT NOT NULL,
  content_type TEXT NOT NULL,
  body TEXT NOT NULL,
  made_at TEXT NOT NULL,
  PRIMARY KEY (study, name)
);
