#include "proto/keys.h"

#include <sys/stat.h>
#include <zmq.h>

#include <array>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/util/files.h"

namespace pileflow::protocol {
namespace {

std::string read_key_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read the key file " + path.string());
  std::string key;
  in >> key;
  if (!is_z85_key(key)) {
    throw std::runtime_error(path.string() + " does not hold a Z85 CURVE key (40 characters); make one with `pileflow keygen`");
  }
  return key;
}

}  // namespace

bool is_z85_key(std::string_view text) {
  static constexpr std::string_view kAlphabet =
      "0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ.-:+=^!/*?&<>()[]{}@%$#";
  if (text.size() != 40) return false;
  for (char c : text) {
    if (kAlphabet.find(c) == std::string_view::npos) return false;
  }
  return true;
}

KeyPair generate_key_pair() {
  if (!zmq_has("curve")) throw std::runtime_error("this libzmq was built without CURVE support");
  std::array<char, 41> public_key{};
  std::array<char, 41> secret_key{};
  if (zmq_curve_keypair(public_key.data(), secret_key.data()) != 0) {
    throw std::runtime_error(std::string("cannot make a CURVE key pair: ") + zmq_strerror(zmq_errno()));
  }
  return {public_key.data(), secret_key.data()};
}

void write_key_pair(const std::string& prefix, const KeyPair& keys) {
  const std::filesystem::path secret = prefix + ".secret";
  const std::filesystem::path public_file = prefix + ".public";
  if (!secret.parent_path().empty()) std::filesystem::create_directories(secret.parent_path());
  util::write_file_atomically(secret, keys.secret_key + "\n");
  ::chmod(secret.c_str(), 0600);
  util::write_file_atomically(public_file, keys.public_key + "\n");
}

KeyPair read_key_pair(const std::string& prefix) {
  return {read_key_file(prefix + ".public"), read_key_file(prefix + ".secret")};
}

std::string read_public_key(const std::string& file) {
  if (std::filesystem::exists(file)) return read_key_file(file);
  return read_key_file(file + ".public");
}

Users Users::load(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read the users file " + file.string());
  Users users;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    // '#' is also a Z85 character, so only a line that starts with it is a comment.
    if (const auto first = line.find_first_not_of(" \t"); first != std::string::npos && line[first] == '#') continue;
    std::stringstream words(line);
    User user;
    std::string flag, extra;
    if (!(words >> user.name)) continue;
    const std::string where = file.string() + ":" + std::to_string(number) + ": ";
    if (!(words >> user.public_key) || !is_z85_key(user.public_key)) {
      throw std::runtime_error(where + "expected `name public-key [admin|worker]` with a 40-character Z85 key");
    }
    if (words >> flag) {
      if (flag != "admin" && flag != "worker") {
        throw std::runtime_error(where + "the third word may only be `admin` or `worker`, not " + flag);
      }
      user.admin = flag == "admin";
      user.worker = flag == "worker";
    }
    if (words >> extra) throw std::runtime_error(where + "unexpected text after the user: " + extra);
    if (users.find_by_name(user.name)) throw std::runtime_error(where + "user " + user.name + " is listed twice");
    users.users_.push_back(user);
  }
  if (users.users_.empty()) throw std::runtime_error(file.string() + " lists no users");
  return users;
}

const User* Users::find_by_raw_key(std::string_view raw_key) const {
  if (raw_key.size() != 32) return nullptr;
  std::array<char, 41> z85{};
  if (zmq_z85_encode(z85.data(), reinterpret_cast<const std::uint8_t*>(raw_key.data()), raw_key.size()) == nullptr) {
    return nullptr;
  }
  for (const auto& user : users_) {
    if (user.public_key == z85.data()) return &user;
  }
  return nullptr;
}

const User* Users::find_by_name(std::string_view name) const {
  for (const auto& user : users_) {
    if (user.name == name) return &user;
  }
  return nullptr;
}

}  // namespace pileflow::protocol
