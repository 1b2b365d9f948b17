#pragma once
// Versioned schema migrations, tracked in PRAGMA user_version. Each migration runs in its
// own transaction; a store written by a newer pileflowd is refused, not guessed at.
#include "server/sqlite.h"

namespace pileflow::server {

// The version this build writes.
int latest_schema_version();

// Brings the store up to latest_schema_version(), then reconciles its measurement columns.
// Throws StoreError for a newer store.
void migrate(Database& db);

// Adds to the measurements table every column of analysis::schema::measurement_columns()
// it lacks (REAL, NULL in rows stored before), so that a new measurement column needs no
// migration of its own. Columns are only ever added.
void reconcile_measurement_columns(Database& db);

}  // namespace pileflow::server
