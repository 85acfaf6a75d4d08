"""ns-3 as the radio (``radio.backend: ns3``): every robot an ns-3 node, every beacon a frame.

``loader`` loads ns-3 once per process (and says so in one line when the extra is missing),
``shim`` is the C++ driver, ``sync`` the engine stepping with its ordering argument, and
``channel`` the asyncmsn side, in place of ``asyncmsn.radio.channel.Channel``. Nothing here
imports ns-3 until a backend is built.
"""
