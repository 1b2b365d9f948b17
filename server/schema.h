#pragma once
// Versioned schema migrations, tracked in PRAGMA user_version. Each migration runs in its
// own transaction; a store written by a newer pileflowd is refused, not guessed at.
#include "server/sqlite.h"

namespace pileflow::server {

// The version this build writes.
int latest_schema_version();

// Brings the store up to latest_schema_version(). Throws StoreError for a newer store.
void migrate(Database& db);

}  // namespace pileflow::server
