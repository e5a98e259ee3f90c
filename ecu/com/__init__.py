"""Communication layer: the codec built from the DBC, E2E protection and per-message validity.

A frame's way in: ``Codec.decode`` (or the batch kernel ``kernels.decode_frame``)
checks ID/length, E2E (``e2e``) and range, then writes physical values into
preallocated buffers. A frame that fails any check changes nothing.
"""
