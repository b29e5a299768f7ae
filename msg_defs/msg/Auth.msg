# Authentication of a message that changes the mission: HMAC-SHA256 with the fleet key (see the
# security page of the docs). All empty/0 = unsigned (a node with a key refuses it).
string key_id                  # id of the fleet key that signed; empty = unsigned
string sender                  # who signed: the sender node's fully qualified name (counters are per sender)
uint64 timestamp_ns            # the sender's wall clock at signing (ns since the Unix epoch)
uint64 counter                 # grows with every message the sender signs; a counter not above the last is a replay
uint8[] tag                    # HMAC-SHA256 over the serialized message with this tag empty (32 bytes)
