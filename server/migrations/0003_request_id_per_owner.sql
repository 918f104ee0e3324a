-- A request id names one create of one owner (AIP-155): two owners may use
-- the same id without seeing, or blocking, each other's study.
DROP INDEX studies_request_id;
CREATE UNIQUE INDEX studies_owner_request_id ON studies (owner, request_id) WHERE request_id <> '';
