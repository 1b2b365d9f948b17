#include "server/handlers.h"

#include <algorithm>

#include "core/analysis/result_schema.h"
#include "core/job/run.h"
#include "core/job/spec.h"
#include "proto/protocol.h"
#include "server/request_error.h"
#include "server/study_table.h"
#include "server/table.h"

namespace pileflow::server {
namespace {

std::uint32_t clamp_limit(std::uint32_t asked, std::uint32_t fallback, std::uint32_t most) {
  return asked == 0 ? fallback : std::min(asked, most);
}

proto::JobInfo require_job(Store& store, std::int64_t id, bool with_result) {
  if (id <= 0) throw RequestError(proto::BAD_REQUEST, "a job id is a positive integer, not " + std::to_string(id));
  auto job = store.job(id, with_result);
  if (!job) throw RequestError(proto::NOT_FOUND, "no job " + std::to_string(id) + "; `pileflow ls` lists the jobs");
  return *job;
}

void submit(HandlerContext& context, const proto::SubmitRequest& request, const Caller& caller,
            proto::Reply& reply) {
  if (request.specs_size() == 0) throw RequestError(proto::BAD_REQUEST, "submit carries no job spec");
  if (request.specs_size() > protocol::kMaxSpecsPerSubmit) {
    throw RequestError(proto::BAD_REQUEST, "a submit carries at most " + std::to_string(protocol::kMaxSpecsPerSubmit) +
                                               " specs, not " + std::to_string(request.specs_size()));
  }
  std::vector<proto::JobSpec> specs(request.specs().begin(), request.specs().end());
  for (std::size_t i = 0; i < specs.size(); ++i) {
    try {
      job::validate(specs[i]);
    } catch (const job::SpecError& e) {
      const std::string which = specs.size() > 1 ? "spec " + std::to_string(i + 1) + " of " + std::to_string(specs.size()) + ": " : "";
      throw RequestError(proto::INVALID_SPEC, which + e.what());
    }
  }
  const std::string& request_id = request.request_id();
  const bool id_ok = request_id.size() <= 64 && std::all_of(request_id.begin(), request_id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
  if (!id_ok) {
    throw RequestError(proto::BAD_REQUEST, "request_id = " + request_id.substr(0, 80) +
                                               ": allowed at most 64 letters, digits, - and _");
  }
  for (const auto& outcome : context.store.submit(specs, caller.name, request.force(), request_id)) {
    reply.add_ids(outcome.id);
    reply.add_existed(outcome.existed);
    reply.add_notes(outcome.note);
  }
}

void list(HandlerContext& context, const proto::ListRequest& request, proto::Reply& reply) {
  if (!request.state().empty() && request.state() != protocol::kQueued && request.state() != protocol::kRunning &&
      !protocol::is_terminal_state(request.state())) {
    throw RequestError(proto::BAD_REQUEST, "unknown state " + request.state() +
                                               "; allowed: queued, running, succeeded, failed, cancelled");
  }
  ListFilter filter{request.state(), request.owner(), request.preset(),
                    clamp_limit(request.limit(), protocol::kDefaultListLimit, protocol::kMaxListLimit),
                    request.before_id()};
  for (auto& job : context.store.list(filter)) *reply.add_jobs() = std::move(job);
}

void cancel(HandlerContext& context, const proto::CancelRequest& request, const Caller& caller,
            proto::Reply& reply) {
  const auto job = require_job(context.store, request.id(), false);
  if (job.owner() != caller.name && !caller.admin) {
    throw RequestError(proto::PERMISSION_DENIED, "job " + std::to_string(job.id()) + " belongs to " + job.owner() +
                                                     "; only " + job.owner() + " or an admin may cancel it");
  }
  switch (context.store.cancel(job.id())) {
    case CancelOutcome::cancelled:
      reply.set_message("job " + std::to_string(job.id()) + " cancelled before it started");
      return;
    case CancelOutcome::running:
      if (!context.pool.cancel(job.id()) && !(context.remote && context.remote->cancel(job.id()))) {
        throw RequestError(proto::CONFLICT, "job " + std::to_string(job.id()) + " is just finishing; see `pileflow show " +
                                                std::to_string(job.id()) + "`");
      }
      context.store.append_event(job.id(), "cancel", "cancel requested by " + caller.name);
      reply.set_message("job " + std::to_string(job.id()) + " is stopping");
      return;
    case CancelOutcome::already_finished:
      throw RequestError(proto::CONFLICT, "job " + std::to_string(job.id()) + " already " + job.state());
  }
}

void events(HandlerContext& context, const proto::EventsRequest& request, proto::Reply& reply) {
  if (request.job_id() != 0) require_job(context.store, request.job_id(), false);
  const auto limit = clamp_limit(request.limit(), protocol::kDefaultEventsLimit, protocol::kMaxEventsLimit);
  for (auto& event : context.store.events(request.job_id(), request.after_id(), limit)) {
    *reply.add_events() = std::move(event);
  }
}

void table(HandlerContext& context, const proto::TableRequest& request, proto::Reply& reply) {
  const std::vector<std::string> by(request.by().begin(), request.by().end());
  if (request.dimension() != 0 && request.dimension() != 2 && request.dimension() != 3) {
    throw RequestError(proto::BAD_REQUEST,
                       "table --dimension " + std::to_string(request.dimension()) + ": allowed 2 or 3");
  }
  auto rows = context.store.fit_rows(request.preset());
  if (request.dimension() != 0) {
    std::erase_if(rows, [&](const auto& row) { return row->spec.dimension() != request.dimension(); });
  }
  if (request.mu().empty()) {
    if (request.has_reference_slope()) {
      throw RequestError(proto::BAD_REQUEST, "table --reference-slope needs --mu pooled|repose|VALUE");
    }
    reply.set_table_json(fit_table(rows, by).dump());
    return;
  }
  StudyQuery query;
  query.mu = request.mu();
  if (request.has_reference_slope()) query.reference_slope = request.reference_slope();
  query.preset = request.preset();
  std::vector<std::int64_t> ids;
  for (const auto& row : rows) ids.push_back(row->job_id);
  reply.set_table_json(study_table_json(rows, by, context.store.measurements(ids), query).dump());
}

void export_files(HandlerContext& context, const proto::ExportRequest& request, proto::Reply& reply) {
  const auto job = require_job(context.store, request.id(), true);
  if (job.state() != protocol::kSucceeded) {
    throw RequestError(proto::CONFLICT, "job " + std::to_string(job.id()) + " is " + job.state() +
                                            "; only succeeded jobs have results to export");
  }
  const std::string id = std::to_string(job.id());
  if (request.snapshots() && request.lammps()) {
    throw RequestError(proto::BAD_REQUEST, "export asks for snapshots or the LAMMPS pile, not both at once");
  }
  if (request.snapshots() || request.lammps()) {
    if (job.spec().model() != proto::MODEL_DEM) {
      throw RequestError(proto::CONFLICT, "job " + id + " is a continuum (ndt) job; only DEM jobs have grains to export");
    }
    const auto names = context.files == nullptr ? std::vector<std::string>{} : context.files->list(job.id());
    std::vector<std::string> wanted;
    for (const auto& name : names) {
      if (request.snapshots() ? is_snapshot_file(name) : (name == "pile.data" || name == "in.pile")) wanted.push_back(name);
    }
    if (wanted.empty()) {
      throw RequestError(proto::NOT_FOUND,
                         request.snapshots()
                             ? "job " + id + " has no snapshots; submit it with --set snapshot_every_s=S to have them"
                             : "job " + id + " has no settled pile kept beside the store (it ran before pileflowd kept them, "
                                   "or with a contact law other than linear, or as a periodic sector; neither is exported)");
    }
    for (auto& [name, content] : context.files->read(job.id(), wanted)) (*reply.mutable_files())[name] = std::move(content);
  } else {
    for (auto& [name, content] : context.store.files(job.id())) (*reply.mutable_files())[name] = std::move(content);
    // Which build computed these numbers (empty fields and physics version 0: stored before
    // provenance was recorded).
    (*reply.mutable_files())["provenance.json"] = job::provenance_json(job.result().provenance()).dump(2) + "\n";
  }
  *reply.add_jobs() = job;
  // The typed measurement rows as the store holds them, for plot and report.
  if (!request.snapshots() && !request.lammps()) {
    const auto rows = context.store.measurements({job.id()});
    if (auto it = rows.find(job.id()); it != rows.end()) {
      *reply.mutable_jobs(0)->mutable_result()->mutable_measurements() = analysis::schema::to_table(it->second);
    }
  }
}

Caller identify(const HandlerContext& context, const proto::Request& request, const Caller& authenticated) {
  if (context.authenticated) return authenticated;
  const std::string& name = request.claimed_user();
  if (name.empty()) return {"anonymous", false};
  const bool printable = name.size() <= 64 && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' || c == '@';
  });
  if (!printable) throw RequestError(proto::BAD_REQUEST, "a user name is at most 64 letters, digits, _ - . @");
  return {name, false};
}

// Under CURVE a worker key only acts as a worker and only a worker key does.
void check_role(const HandlerContext& context, const proto::Request& request, const Caller& caller) {
  if (!context.authenticated) return;
  const auto body = request.body_case();
  const bool worker_request = body == proto::Request::kWorkerTake || body == proto::Request::kWorkerReport ||
                              body == proto::Request::kWorkerFinish;
  if (worker_request && !caller.worker) {
    throw RequestError(proto::PERMISSION_DENIED, "the key of " + caller.name +
                                                     " is not listed with the worker role; only worker keys "
                                                     "(`name public-key worker` in the users file) take jobs");
  }
  if (!worker_request && caller.worker && body != proto::Request::kPing) {
    throw RequestError(proto::PERMISSION_DENIED, caller.name + " holds a worker key; a worker key only takes and runs jobs");
  }
}

void dispatch(HandlerContext& context, const proto::Request& request, const Caller& caller, proto::Reply& reply) {
  switch (request.body_case()) {
    case proto::Request::kSubmit:
      return submit(context, request.submit(), caller, reply);
    case proto::Request::kList:
      return list(context, request.list(), reply);
    case proto::Request::kShow:
      *reply.add_jobs() = require_job(context.store, request.show().id(), true);
      if (context.remote) context.remote->describe(*reply.mutable_jobs(0));
      return;
    case proto::Request::kCancel:
      return cancel(context, request.cancel(), caller, reply);
    case proto::Request::kEvents:
      return events(context, request.events(), reply);
    case proto::Request::kTable:
      return table(context, request.table(), reply);
    case proto::Request::kExport:
      return export_files(context, request.export_(), reply);
    case proto::Request::kPing:
      reply.set_user(caller.name);
      reply.set_message("pileflowd protocol " + std::to_string(protocol::kVersion) + ", store schema " +
                        std::to_string(context.store.schema_version()));
      return;
    case proto::Request::kWorkerTake:
    case proto::Request::kWorkerReport:
    case proto::Request::kWorkerFinish:
      if (!context.remote) throw RequestError(proto::BAD_REQUEST, "this pileflowd takes no remote workers");
      return context.remote->answer(request, caller.name, reply);
    case proto::Request::BODY_NOT_SET:
      throw RequestError(proto::BAD_REQUEST, "the request names no operation");
  }
  throw RequestError(proto::BAD_REQUEST, "unknown operation " + std::to_string(request.body_case()));
}

}  // namespace

proto::Reply answer(HandlerContext& context, const std::string& request_bytes, const Caller& authenticated_caller) {
  proto::Reply reply;
  reply.set_protocol_version(protocol::kVersion);
  reply.set_code(proto::OK);
  try {
    proto::Request request;
    if (!request.ParseFromString(request_bytes)) {
      throw RequestError(proto::BAD_REQUEST, "the " + std::to_string(request_bytes.size()) +
                                                 " bytes received are not a pileflow Request message");
    }
    if (request.protocol_version() != protocol::kVersion) {
      throw RequestError(proto::BAD_VERSION, "protocol version " + std::to_string(request.protocol_version()) +
                                                 " is not spoken here (this pileflowd speaks " +
                                                 std::to_string(protocol::kVersion) + "); use a matching pileflow");
    }
    const Caller caller = identify(context, request, authenticated_caller);
    check_role(context, request, caller);
    dispatch(context, request, caller, reply);
  } catch (const RequestError& e) {
    reply.Clear();
    reply.set_protocol_version(protocol::kVersion);
    reply.set_code(e.code());
    reply.set_message(e.what());
  } catch (const std::exception& e) {
    reply.Clear();
    reply.set_protocol_version(protocol::kVersion);
    reply.set_code(proto::INTERNAL);
    reply.set_message(std::string("pileflowd could not answer: ") + e.what());
  }
  return reply;
}

}  // namespace pileflow::server
