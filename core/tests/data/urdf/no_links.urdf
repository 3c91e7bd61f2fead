<?xml version="1.0"?>
<!-- A robot element without any link. -->
<robot name="empty">
</robot>
