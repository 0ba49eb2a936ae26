// The io layer's sources arrive with issue 2; this keeps the target a real library meanwhile.
namespace surfwrap {}
