-- 0004: the warnings of a succeeded job's result (result.json's "warnings", a JSON array of
--   strings; '[]' for the results stored before and for results without any).
ALTER TABLE results ADD COLUMN warnings TEXT NOT NULL DEFAULT '[]';
