-- 0001: studies, jobs and their link, results, statistics, particles, contacts.
-- Append-only: never edit a migration that has shipped; add the next NNNN_*.sql instead.

CREATE TABLE studies (
  key        INTEGER PRIMARY KEY,
  id         TEXT    NOT NULL UNIQUE,
  name       TEXT    NOT NULL,
  spec       TEXT    NOT NULL,
  created_at REAL    NOT NULL
);

CREATE TABLE jobs (
  key                  INTEGER PRIMARY KEY,
  id                   TEXT    NOT NULL UNIQUE,
  hash                 TEXT    NOT NULL UNIQUE,
  params               TEXT    NOT NULL,
  analysis             TEXT    NOT NULL DEFAULT '{}',
  engine_version       TEXT    NOT NULL,
  seed                 INTEGER NOT NULL,
  state                TEXT    NOT NULL DEFAULT 'queued'
                       CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  attempts             INTEGER NOT NULL DEFAULT 0,
  step                 INTEGER NOT NULL DEFAULT 0,
  steps_max            INTEGER NOT NULL DEFAULT 0,
  progress             REAL    NOT NULL DEFAULT 0,
  kinetic_energy       REAL,
  particle_steps_per_s REAL,
  created_at           REAL    NOT NULL,
  started_at           REAL,
  finished_at          REAL,
  error                TEXT,
  executor             TEXT,
  worker_pid           INTEGER
);
CREATE INDEX jobs_state ON jobs (state);

CREATE TABLE study_jobs (
  study    INTEGER NOT NULL REFERENCES studies (key) ON DELETE CASCADE,
  job      INTEGER NOT NULL REFERENCES jobs (key) ON DELETE CASCADE,
  position INTEGER NOT NULL,
  sweep    TEXT    NOT NULL,
  PRIMARY KEY (study, job)
) WITHOUT ROWID;
CREATE INDEX study_jobs_job ON study_jobs (job);

CREATE TABLE results (
  job         INTEGER PRIMARY KEY REFERENCES jobs (key) ON DELETE CASCADE,
  state       TEXT NOT NULL,
  params      TEXT NOT NULL,
  packing     TEXT NOT NULL,
  run         TEXT NOT NULL,
  ingested_at REAL NOT NULL
);

CREATE TABLE statistics (
  job   INTEGER NOT NULL REFERENCES jobs (key) ON DELETE CASCADE,
  name  TEXT    NOT NULL,
  value TEXT    NOT NULL,
  PRIMARY KEY (job, name)
) WITHOUT ROWID;

CREATE TABLE particles (
  job    INTEGER NOT NULL REFERENCES jobs (key) ON DELETE CASCADE,
  id     INTEGER NOT NULL,
  x REAL, y REAL, z REAL,
  vx REAL, vy REAL, vz REAL,
  wx REAL, wy REAL, wz REAL,
  radius REAL    NOT NULL,
  frozen INTEGER NOT NULL,
  PRIMARY KEY (job, id)
) WITHOUT ROWID;

CREATE TABLE contacts (
  job  INTEGER NOT NULL REFERENCES jobs (key) ON DELETE CASCADE,
  seq  INTEGER NOT NULL,
  i    INTEGER NOT NULL,
  j    INTEGER,
  kind TEXT    NOT NULL CHECK (kind IN ('pp', 'pf', 'pw')),
  wall TEXT,
  fnx REAL, fny REAL, fnz REAL,
  ftx REAL, fty REAL, ftz REAL,
  cx REAL, cy REAL, cz REAL,
  overlap REAL NOT NULL,
  nx REAL, ny REAL, nz REAL,
  PRIMARY KEY (job, seq)
) WITHOUT ROWID;
