#pragma once
// A SQLite VFS shim for fault injection, as SQLite's own tests do: it wraps the default VFS
// and makes the Nth xWrite (counting every file: database, WAL, journal) fail with a chosen
// error (SQLITE_IOERR_WRITE, SQLITE_FULL), and every write after it while `sticky`.
// install() makes it the default VFS for connections opened afterwards in this process.
#include <sqlite3.h>

#include <atomic>
#include <cstring>

namespace pileflow::testing {

class FaultVfs {
 public:
  static FaultVfs& instance() {
    static FaultVfs vfs;
    return vfs;
  }
  void install() {
    if (!installed_) sqlite3_vfs_register(&vfs_, 1);
    installed_ = true;
  }
  // Fails write number n (1-based) from now on; n = 0 disarms.
  void arm(long n, int error, bool sticky = true) {
    writes_ = 0;
    fail_at_ = n;
    error_ = error;
    sticky_ = sticky;
    failed_ = 0;
  }
  void disarm() { fail_at_ = 0; }
  long writes() const { return writes_; }
  long failures() const { return failed_; }

 private:
  struct File {
    sqlite3_file base;
    sqlite3_file* real;
  };

  FaultVfs() {
    real_ = sqlite3_vfs_find(nullptr);
    std::memset(&vfs_, 0, sizeof vfs_);
    vfs_.iVersion = 1;
    vfs_.szOsFile = static_cast<int>(sizeof(File)) + real_->szOsFile;
    vfs_.mxPathname = real_->mxPathname;
    vfs_.zName = "pileflow-fault";
    vfs_.xOpen = &open;
    vfs_.xDelete = [](sqlite3_vfs*, const char* name, int sync) { return self().real_->xDelete(self().real_, name, sync); };
    vfs_.xAccess = [](sqlite3_vfs*, const char* name, int flags, int* out) {
      return self().real_->xAccess(self().real_, name, flags, out);
    };
    vfs_.xFullPathname = [](sqlite3_vfs*, const char* name, int n, char* out) {
      return self().real_->xFullPathname(self().real_, name, n, out);
    };
    vfs_.xDlOpen = [](sqlite3_vfs*, const char* name) { return self().real_->xDlOpen(self().real_, name); };
    vfs_.xDlError = [](sqlite3_vfs*, int n, char* out) { self().real_->xDlError(self().real_, n, out); };
    vfs_.xDlSym = [](sqlite3_vfs*, void* handle, const char* symbol) {
      return self().real_->xDlSym(self().real_, handle, symbol);
    };
    vfs_.xDlClose = [](sqlite3_vfs*, void* handle) { self().real_->xDlClose(self().real_, handle); };
    vfs_.xRandomness = [](sqlite3_vfs*, int n, char* out) { return self().real_->xRandomness(self().real_, n, out); };
    vfs_.xSleep = [](sqlite3_vfs*, int us) { return self().real_->xSleep(self().real_, us); };
    vfs_.xCurrentTime = [](sqlite3_vfs*, double* out) { return self().real_->xCurrentTime(self().real_, out); };
    vfs_.xGetLastError = [](sqlite3_vfs*, int n, char* out) { return self().real_->xGetLastError(self().real_, n, out); };

    std::memset(&methods_, 0, sizeof methods_);
    methods_.iVersion = 3;
    methods_.xClose = [](sqlite3_file* f) {
      sqlite3_file* real = real_of(f);
      const int rc = real->pMethods ? real->pMethods->xClose(real) : SQLITE_OK;
      return rc;
    };
    methods_.xRead = [](sqlite3_file* f, void* out, int n, sqlite3_int64 at) {
      return real_of(f)->pMethods->xRead(real_of(f), out, n, at);
    };
    methods_.xWrite = [](sqlite3_file* f, const void* data, int n, sqlite3_int64 at) {
      FaultVfs& v = self();
      const long count = ++v.writes_;
      if (v.fail_at_ > 0 && (count == v.fail_at_ || (v.sticky_ && count > v.fail_at_))) {
        ++v.failed_;
        return v.error_.load();
      }
      return real_of(f)->pMethods->xWrite(real_of(f), data, n, at);
    };
    methods_.xTruncate = [](sqlite3_file* f, sqlite3_int64 size) { return real_of(f)->pMethods->xTruncate(real_of(f), size); };
    methods_.xSync = [](sqlite3_file* f, int flags) { return real_of(f)->pMethods->xSync(real_of(f), flags); };
    methods_.xFileSize = [](sqlite3_file* f, sqlite3_int64* out) { return real_of(f)->pMethods->xFileSize(real_of(f), out); };
    methods_.xLock = [](sqlite3_file* f, int level) { return real_of(f)->pMethods->xLock(real_of(f), level); };
    methods_.xUnlock = [](sqlite3_file* f, int level) { return real_of(f)->pMethods->xUnlock(real_of(f), level); };
    methods_.xCheckReservedLock = [](sqlite3_file* f, int* out) {
      return real_of(f)->pMethods->xCheckReservedLock(real_of(f), out);
    };
    methods_.xFileControl = [](sqlite3_file* f, int op, void* arg) {
      return real_of(f)->pMethods->xFileControl(real_of(f), op, arg);
    };
    methods_.xSectorSize = [](sqlite3_file* f) { return real_of(f)->pMethods->xSectorSize(real_of(f)); };
    methods_.xDeviceCharacteristics = [](sqlite3_file* f) {
      return real_of(f)->pMethods->xDeviceCharacteristics(real_of(f));
    };
    methods_.xShmMap = [](sqlite3_file* f, int page, int size, int extend, void volatile** out) {
      return real_of(f)->pMethods->xShmMap(real_of(f), page, size, extend, out);
    };
    methods_.xShmLock = [](sqlite3_file* f, int offset, int n, int flags) {
      return real_of(f)->pMethods->xShmLock(real_of(f), offset, n, flags);
    };
    methods_.xShmBarrier = [](sqlite3_file* f) { real_of(f)->pMethods->xShmBarrier(real_of(f)); };
    methods_.xShmUnmap = [](sqlite3_file* f, int remove) { return real_of(f)->pMethods->xShmUnmap(real_of(f), remove); };
    methods_.xFetch = [](sqlite3_file* f, sqlite3_int64 at, int n, void** out) {
      return real_of(f)->pMethods->xFetch(real_of(f), at, n, out);
    };
    methods_.xUnfetch = [](sqlite3_file* f, sqlite3_int64 at, void* p) {
      return real_of(f)->pMethods->xUnfetch(real_of(f), at, p);
    };
  }

  static FaultVfs& self() { return instance(); }
  static sqlite3_file* real_of(sqlite3_file* f) { return reinterpret_cast<File*>(f)->real; }

  static int open(sqlite3_vfs*, const char* name, sqlite3_file* file, int flags, int* out_flags) {
    FaultVfs& v = self();
    File* wrapped = reinterpret_cast<File*>(file);
    wrapped->real = reinterpret_cast<sqlite3_file*>(wrapped + 1);
    wrapped->base.pMethods = nullptr;
    const int rc = v.real_->xOpen(v.real_, name, wrapped->real, flags, out_flags);
    // The unix VFS's files have version 3 methods (WAL's shared memory, memory maps).
    if (wrapped->real->pMethods != nullptr) wrapped->base.pMethods = &v.methods_;
    return rc;
  }

  sqlite3_vfs* real_;
  sqlite3_vfs vfs_;
  sqlite3_io_methods methods_;
  bool installed_ = false;
  std::atomic<long> writes_{0}, fail_at_{0}, failed_{0};
  std::atomic<int> error_{SQLITE_IOERR_WRITE};
  std::atomic<bool> sticky_{true};
};

}  // namespace pileflow::testing
