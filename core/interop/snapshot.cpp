#include "core/interop/snapshot.h"

#include <algorithm>
#include <cstdio>
#include <limits>

namespace pileflow::interop {
namespace {

void put(std::string& out, double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  out += buf;
}

template <class T>
void put_integer(std::string& out, T v) {
  out += std::to_string(v);
}

// Lower and upper bounds of the grains (centre -+ radius) on one axis; a unit box around
// 0 for an empty snapshot.
void bounds(const std::vector<double>& c, const std::vector<double>& d, double& lo, double& hi) {
  lo = std::numeric_limits<double>::infinity();
  hi = -lo;
  for (std::size_t i = 0; i < c.size(); ++i) {
    lo = std::min(lo, c[i] - 0.5 * d[i]);
    hi = std::max(hi, c[i] + 0.5 * d[i]);
  }
  if (c.empty()) lo = -0.5, hi = 0.5;
}

void data_array(std::string& out, const char* type, const char* name, int components) {
  out += "        <DataArray type=\"";
  out += type;
  out += "\" Name=\"";
  out += name;
  out += "\"";
  if (components > 1) out += " NumberOfComponents=\"" + std::to_string(components) + "\"";
  out += " format=\"ascii\">\n";
}

template <class Each>
void values(std::string& out, std::size_t n, Each each) {
  for (std::size_t i = 0; i < n; ++i) {
    out += i % 4 == 0 ? "          " : " ";
    each(i);
    if (i % 4 == 3 || i + 1 == n) out += "\n";
  }
}

}  // namespace

std::string snapshot_stem(std::uint32_t index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "snapshot-%06u", index);
  return buf;
}

std::string snapshot_dump(const GrainSnapshot& s) {
  std::string out = "ITEM: TIMESTEP\n" + std::to_string(s.step) + "\nITEM: TIME\n";
  put(out, s.t_s);
  out += "\nITEM: NUMBER OF ATOMS\n" + std::to_string(s.size()) + "\nITEM: BOX BOUNDS ff ff ff\n";
  for (const auto* c : {&s.x, &s.y, &s.z}) {
    double lo = 0, hi = 0;
    bounds(*c, s.diameter, lo, hi);
    put(out, lo);
    out += " ";
    put(out, hi);
    out += "\n";
  }
  out += "ITEM: ATOMS id type x y z vx vy vz omegax omegay omegaz diameter\n";
  for (std::size_t i = 0; i < s.size(); ++i) {
    put_integer(out, s.id[i]);
    out += s.floor[i] ? " 2" : " 1";
    for (const auto* c : {&s.x, &s.y, &s.z, &s.vx, &s.vy, &s.vz, &s.wx, &s.wy, &s.wz, &s.diameter}) {
      out += " ";
      put(out, (*c)[i]);
    }
    out += "\n";
  }
  return out;
}

GrainSnapshot snapshot_from_dump(const DumpFrame& f, std::uint32_t index) {
  const std::string at = "snapshot dump at step " + std::to_string(f.step);
  if (f.type.empty()) throw DumpError(at + " has no type column (1 free, 2 floor)");
  if (!f.has_velocity() || !f.has_spin()) throw DumpError(at + " lacks vx vy vz or omegax omegay omegaz");
  if (f.diameter.empty()) throw DumpError(at + " has no diameter column");
  if (!f.has_time) throw DumpError(at + " has no ITEM: TIME");
  GrainSnapshot s;
  s.index = index;
  s.step = f.step;
  s.t_s = f.time;
  s.id = f.id;
  for (int type : f.type) {
    if (type != 1 && type != 2) throw DumpError(at + " has a grain of type " + std::to_string(type) + " (allowed 1, 2)");
    s.floor.push_back(type == 2 ? 1 : 0);
  }
  s.x = f.x, s.y = f.y, s.z = f.z;
  s.vx = f.vx, s.vy = f.vy, s.vz = f.vz;
  s.wx = f.omegax, s.wy = f.omegay, s.wz = f.omegaz;
  s.diameter = f.diameter;
  return s;
}

std::string snapshot_vtp(const GrainSnapshot& s) {
  const std::size_t n = s.size();
  std::string out =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
      "  <PolyData>\n"
      "    <FieldData>\n"
      "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">";
  put(out, s.t_s);
  out += "</DataArray>\n      <DataArray type=\"UInt64\" Name=\"step\" NumberOfTuples=\"1\" format=\"ascii\">" +
         std::to_string(s.step) + "</DataArray>\n    </FieldData>\n";
  out += "    <Piece NumberOfPoints=\"" + std::to_string(n) +
         "\" NumberOfVerts=\"" + std::to_string(n) + "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
  out += "      <Points>\n";
  data_array(out, "Float64", "position", 3);
  values(out, n, [&](std::size_t i) {
    put(out, s.x[i]), out += " ", put(out, s.y[i]), out += " ", put(out, s.z[i]);
  });
  out += "        </DataArray>\n      </Points>\n";
  out += "      <PointData Scalars=\"diameter\" Vectors=\"velocity\">\n";
  data_array(out, "UInt64", "id", 1);
  values(out, n, [&](std::size_t i) { put_integer(out, s.id[i]); });
  out += "        </DataArray>\n";
  data_array(out, "UInt8", "floor", 1);
  values(out, n, [&](std::size_t i) { put_integer(out, static_cast<unsigned>(s.floor[i])); });
  out += "        </DataArray>\n";
  data_array(out, "Float64", "diameter", 1);
  values(out, n, [&](std::size_t i) { put(out, s.diameter[i]); });
  out += "        </DataArray>\n";
  data_array(out, "Float64", "radius", 1);
  values(out, n, [&](std::size_t i) { put(out, 0.5 * s.diameter[i]); });
  out += "        </DataArray>\n";
  data_array(out, "Float64", "velocity", 3);
  values(out, n, [&](std::size_t i) {
    put(out, s.vx[i]), out += " ", put(out, s.vy[i]), out += " ", put(out, s.vz[i]);
  });
  out += "        </DataArray>\n";
  data_array(out, "Float64", "spin", 3);
  values(out, n, [&](std::size_t i) {
    put(out, s.wx[i]), out += " ", put(out, s.wy[i]), out += " ", put(out, s.wz[i]);
  });
  out += "        </DataArray>\n      </PointData>\n";
  out += "      <Verts>\n";
  data_array(out, "Int64", "connectivity", 1);
  values(out, n, [&](std::size_t i) { put_integer(out, i); });
  out += "        </DataArray>\n";
  data_array(out, "Int64", "offsets", 1);
  values(out, n, [&](std::size_t i) { put_integer(out, i + 1); });
  out += "        </DataArray>\n      </Verts>\n";
  out += "    </Piece>\n  </PolyData>\n</VTKFile>\n";
  return out;
}

std::string snapshot_pvd(const std::vector<PvdEntry>& entries) {
  std::string out =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const auto& e : entries) {
    out += "    <DataSet timestep=\"";
    put(out, e.t_s);
    out += "\" group=\"\" part=\"0\" file=\"" + e.file + "\"/>\n";
  }
  out += "  </Collection>\n</VTKFile>\n";
  return out;
}

}  // namespace pileflow::interop
