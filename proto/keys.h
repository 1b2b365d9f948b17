#pragma once
// CURVE keys as Z85 text files (PREFIX.public, PREFIX.secret) and the users file
// (`name public-key [admin|worker]` per line; lines starting with `#` are comments).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace pileflow::protocol {

struct KeyPair {
  std::string public_key;  // Z85, 40 characters
  std::string secret_key;  // Z85, 40 characters
};

// Throws std::runtime_error when this libzmq was built without CURVE.
KeyPair generate_key_pair();
// Writes PREFIX.public (0644) and PREFIX.secret (0600).
void write_key_pair(const std::string& prefix, const KeyPair& keys);
KeyPair read_key_pair(const std::string& prefix);
// A public key file; FILE itself, or FILE.public when FILE names a prefix.
std::string read_public_key(const std::string& file);

struct User {
  std::string name;
  std::string public_key;  // Z85
  bool admin = false;
  bool worker = false;  // a `pileflow worker` key: may take and run jobs, nothing else
};

class Users {
 public:
  static Users load(const std::filesystem::path& file);
  // The user with this raw 32-byte CURVE key, if listed.
  const User* find_by_raw_key(std::string_view raw_key) const;
  const User* find_by_name(std::string_view name) const;
  std::size_t size() const { return users_.size(); }

 private:
  std::vector<User> users_;
};

bool is_z85_key(std::string_view text);

}  // namespace pileflow::protocol
